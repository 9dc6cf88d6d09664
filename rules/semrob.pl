/*  semrob: the Prolog predicates semrob offers over its knowledge base.

    Load it in semrob (it is consulted automatically) or in plain swipl beside a fact module
    written by semrob (module semrob_kb, exporting kb_subclass/2, kb_cover/2,
    kb_subproperty/2, kb_type/2, kb_triple/3 and kb_prefix/2).

    Class and individual names are full IRIs as atoms, or Prefix:Local terms with a known
    prefix, e.g.  ?- subclass_of(knowrob:'Bread', C).   (quote local names that start with an
    upper-case letter, or Prolog reads them as variables).

    The subclass relation is the knowledge base's precomputed reflexive-transitive closure of
    rdfs:subClassOf (owl:equivalentClass counted both ways), so every call is an indexed
    lookup, never a search; so is the sub-property relation (rdfs:subPropertyOf,
    owl:equivalentProperty both ways).
*/
:- module(semrob,
          [ subclass_of/2,          % ?Sub, ?Super
            instance_of/2,          % ?Individual, ?Class
            triple/3,               % ?Subject, ?Predicate, ?Object
            subproperty_of/2,       % ?Sub, ?Super
            holds/3,                % ?Subject, ?Property, ?Object (sub-properties, inverses)
            iri/2,                  % +Name, -IRI
            rdfs_subclass_of/2,     % KnowRob-era alias of subclass_of/2
            owl_subclass_of/2,      % KnowRob-era alias of subclass_of/2
            rdfs_individual_of/2,   % KnowRob-era alias of instance_of/2
            task/1,                 % ?Name
            task_step/3,            % ?Name, ?Index, ?Activity
            task_role/4,            % ?Name, ?Index, ?Role, ?Value
            task_before/3,          % ?Name, ?Before, ?After
            task_together/3         % ?Name, ?Index, ?Other
          ]).
:- use_module(library(solution_sequences)).
:- use_module(library(assoc)).

%!  iri(+Name, -IRI) is det.
%
%   IRI is the full IRI for Name: an atom is taken as it is, Prefix:Local is expanded with the
%   knowledge base's prefix table. A variable stays a variable. An unknown prefix is an
%   existence error, not a silent failure: knowrb:'Bread' is a typo, not a class with no
%   subclasses.
iri(Name, IRI) :- var(Name), !, IRI = Name.
iri(Prefix:Local, IRI) :- !,
    atom(Prefix), atom(Local),
    (   semrob_kb:kb_prefix(Prefix, Namespace)
    ->  atom_concat(Namespace, Local, IRI)
    ;   existence_error(prefix, Prefix)
    ).
iri(IRI, IRI).

%!  subclass_of(?Sub, ?Super) is nondet.
%
%   Sub is Super or a subclass of it, directly or through any chain of subclass and
%   equivalence axioms.
subclass_of(Sub, Super) :-
    iri(Sub, S),
    iri(Super, P),
    semrob_kb:kb_subclass(S, P).

%!  instance_of(?Individual, ?Class) is nondet.
%
%   Individual is typed with Class or with any subclass of it. Each pair is given once.
instance_of(Individual, Class) :-
    iri(Individual, I),
    iri(Class, C),
    (   nonvar(I)
    ->  distinct(C, (semrob_kb:kb_type(I, D), semrob_kb:kb_subclass(D, C)))
    ;   distinct(I-C, (semrob_kb:kb_subclass(D, C), semrob_kb:kb_type(I, D)))
    ).

%!  triple(?Subject, ?Predicate, ?Object) is nondet.
%
%   A triple of any graph of the knowledge base. Literals are literal(Value) for plain
%   strings, literal(type(Datatype, Lexical)) and literal(lang(Language, Lexical)), as in
%   SWI-Prolog's semweb; blank nodes are atoms starting with '_:'; an RDF 1.2 triple term is
%   triple(Subject, Predicate, Object).
triple(Subject, Predicate, Object) :-
    iri(Subject, S),
    iri(Predicate, P),
    object_iri(Object, O),
    semrob_kb:kb_triple(S, P, O).

%!  subproperty_of(?Sub, ?Super) is nondet.
%
%   Sub is Super or a sub-property of it, through any chain of rdfs:subPropertyOf and
%   owl:equivalentProperty axioms. Properties that take part in no such axiom and are not
%   declared are not listed.
subproperty_of(Sub, Super) :-
    iri(Sub, S),
    iri(Super, P),
    semrob_kb:kb_subproperty(S, P).

%!  holds(?Subject, ?Property, ?Object) is nondet.
%
%   A triple of the knowledge base with Property or any of its sub-properties, as KnowRob's
%   holds/3 and rdf_has/3 read one: with hasPart below hasComponent, every hasPart triple
%   also holds for hasComponent. A triple of an inverse property (owl:inverseOf, declared
%   either way round) holds read backwards, and so does one of a symmetric property: with
%   partOf the inverse of hasPart, wheel partOf car gives car hasPart wheel. What follows
%   from transitive properties and property chains is HermiT's to infer: after
%   `semrob reason --property-values` those triples are in graph:inferred, which holds/3
%   reads with the rest. Each answer is given once.
holds(Subject, Property, Object) :-
    iri(Subject, S),
    iri(Property, P),
    object_iri(Object, O),
    (   nonvar(P)
    ->  property_ways(P, below, Ways),
        distinct(S-O, ( member(Stated-Way, Ways), stated(Way, S, Stated, O) ))
    ;   % The ways up from each property stated, worked out once for all its triples.
        findall(Stated, ( semrob_kb:kb_triple(S, Stated, O)
                        ; semrob_kb:kb_triple(O, Stated, S) ), Found),
        sort(Found, Properties),
        findall(Stated-Ways, ( member(Stated, Properties),
                               property_ways(Stated, above, Ways) ), Pairs),
        list_to_assoc(Pairs, WaysOf),
        distinct(S-P-O, ( (   Way = forward, semrob_kb:kb_triple(S, Stated, O)
                          ;   Way = backward, semrob_kb:kb_triple(O, Stated, S),
                              \+ S = literal(_)
                          ),
                          get_assoc(Stated, WaysOf, Ways),
                          member(P-Way, Ways) ))
    ).

stated(forward, S, Property, O) :-
    semrob_kb:kb_triple(S, Property, O).
stated(backward, S, Property, O) :-
    semrob_kb:kb_triple(O, Property, S),
    \+ S = literal(_).

%   property_ways(+Property, +Toward, -Ways): with Toward = below, each property whose triples
%   say something of Property, as Stated-Way: forward (S Stated O says S Property O) or
%   backward (O Stated S says it). With Toward = above, each property a triple of Property
%   says something of, the same way. A property's own triples come first; the ways go down
%   (up) sub-properties and turn at every inverse and symmetric property, to a fixpoint.
property_ways(Property, Toward, Ways) :-
    ways_from([Property-forward], Toward, [Property-forward], Ways).

ways_from([], _, Ways, Ways).
ways_from([Property-Way|Todo], Toward, Seen, Ways) :-
    findall(Next-Way, related_property(Toward, Property, Next), Along),
    turned(Way, Turned),
    findall(Next-Turned, read_backwards(Property, Next), Back),
    append(Along, Back, Found),
    unseen(Found, Seen, New),
    append(Seen, New, Seen1),
    append(Todo, New, Todo1),
    ways_from(Todo1, Toward, Seen1, Ways).

unseen([], _, []).
unseen([Way|Ways], Seen, New) :-
    (   memberchk(Way, Seen)
    ->  unseen(Ways, Seen, New)
    ;   New = [Way|New1],
        unseen(Ways, [Way|Seen], New1)
    ).

turned(forward, backward).
turned(backward, forward).

related_property(below, Super, Sub) :-
    semrob_kb:kb_subproperty(Sub, Super), Sub \== Super.
related_property(above, Sub, Super) :-
    semrob_kb:kb_subproperty(Sub, Super), Super \== Sub.

% read_backwards(+P, ?Q): a triple S Q O also says O P S (each is the other's inverse, or
% P = Q is symmetric).
read_backwards(P, Q) :-
    (   semrob_kb:kb_triple(P, 'http://www.w3.org/2002/07/owl#inverseOf', Q)
    ;   semrob_kb:kb_triple(Q, 'http://www.w3.org/2002/07/owl#inverseOf', P)
    ;   semrob_kb:kb_triple(P, 'http://www.w3.org/1999/02/22-rdf-syntax-ns#type',
                            'http://www.w3.org/2002/07/owl#SymmetricProperty'),
        Q = P
    ).

object_iri(O, O) :- var(O), !.
object_iri(literal(L), literal(L)) :- !.
object_iri(Name, IRI) :- iri(Name, IRI).

%!  rdfs_subclass_of(?Sub, ?Super) is nondet.
%   KnowRob-era name of subclass_of/2.
rdfs_subclass_of(Sub, Super) :- subclass_of(Sub, Super).

%!  owl_subclass_of(?Sub, ?Super) is nondet.
%   KnowRob-era name of subclass_of/2 (the closure already holds equivalences; inferences of
%   the OWL reasoner join it once `semrob reason` has run).
owl_subclass_of(Sub, Super) :- subclass_of(Sub, Super).

%!  rdfs_individual_of(?Individual, ?Class) is nondet.
%   KnowRob-era name of instance_of/2.
rdfs_individual_of(Individual, Class) :- instance_of(Individual, Class).

%!  task(?Name) is nondet.
%
%   Name (an atom) names a task saved in the task store; only its current version counts,
%   the earlier ones it keeps are marked semrob:supersededBy.
task(Name) :-
    current_task(Name, _).

current_task(Name, Task) :-
    (   atom(Name)
    ->  semrob_kb:kb_triple(Task, 'http://www.w3.org/2000/01/rdf-schema#label', literal(Name)),
        semrob_kb:kb_type(Task, 'http://semrob.org/ontology/semrob.owl#Task')
    ;   semrob_kb:kb_type(Task, 'http://semrob.org/ontology/semrob.owl#Task'),
        semrob_kb:kb_triple(Task, 'http://www.w3.org/2000/01/rdf-schema#label', literal(Name))
    ),
    \+ semrob_kb:kb_triple(Task, 'http://semrob.org/ontology/semrob.owl#supersededBy', _).

%!  task_step(?Name, ?Index, ?Activity) is nondet.
%
%   Step Index (from 0) of task Name does Activity (an activity class IRI, or Prefix:Local).
task_step(Name, Index, Activity) :-
    iri(Activity, A),
    task_step_node(Name, Index, Step),
    semrob_kb:kb_triple(Step, 'http://semrob.org/ontology/semrob.owl#stepActivity', A).

task_step_node(Name, Index, Step) :-
    current_task(Name, Task),
    semrob_kb:kb_triple(Task, 'http://semrob.org/ontology/semrob.owl#hasStep', Step),
    semrob_kb:kb_triple(Step, 'http://semrob.org/ontology/semrob.owl#stepIndex',
                        literal(type(_, Lexical))),
    atom_number(Lexical, Index).

%!  task_role(?Name, ?Index, ?Role, ?Value) is nondet.
%
%   In step Index of task Name, Role (object_in_hand, acted_on, target, tool, hand) is filled
%   by Value: a class IRI when the role is open, an individual IRI when it is bound.
task_role(Name, Index, Role, Value) :-
    iri(Value, V),
    task_step_node(Name, Index, Step),
    role_property(Role, Property),
    semrob_kb:kb_triple(Step, Property, V).

role_property(object_in_hand, 'http://semrob.org/ontology/semrob.owl#roleObjectInHand').
role_property(acted_on, 'http://semrob.org/ontology/semrob.owl#roleObjectActedOn').
role_property(target, 'http://semrob.org/ontology/semrob.owl#roleTarget').
role_property(tool, 'http://semrob.org/ontology/semrob.owl#roleTool').
role_property(hand, 'http://semrob.org/ontology/semrob.owl#roleHand').

%!  task_before(?Name, ?Before, ?After) is nondet.
%
%   In task Name, step Before must finish before step After starts.
task_before(Name, Before, After) :-
    task_step_node(Name, Before, A),
    semrob_kb:kb_triple(A, 'http://semrob.org/ontology/semrob.owl#stepBefore', B),
    task_step_node(Name, After, B).

%!  task_together(?Name, ?Index, ?Other) is nondet.
%
%   In task Name, steps Index and Other run at the same time (one on each hand).
task_together(Name, Index, Other) :-
    task_step_node(Name, Index, A),
    (   semrob_kb:kb_triple(A, 'http://semrob.org/ontology/semrob.owl#stepWith', B)
    ;   semrob_kb:kb_triple(B, 'http://semrob.org/ontology/semrob.owl#stepWith', A)
    ),
    task_step_node(Name, Other, B).
