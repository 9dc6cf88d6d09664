/*  swi_instances.pl: time semweb rdfs_individual_of/2 (all individuals of a class, its
    subclasses included) for a list of classes (plain swipl, no semrob).

    usage: swipl swi_instances.pl Source ClassesFile MembersOut Repeats

    Source is an RDF/XML file (loaded with rdf_load/2) or a snapshot written by rdf_save_db/1
    (extension .db, loaded with rdf_load_db/1); either way the load is not timed.
    ClassesFile holds facts cls(Index, ClassIRI). For every class the goal
        findall(I, rdfs_individual_of(I, Class), L)
    is timed Repeats times (get_time/1, microsecond resolution). Members (deduplicated) are
    written to MembersOut as "Index<TAB>IRI" lines, outside the timed calls. Prints one line per
    class:  cls Index Length Unique Seconds1 Seconds2 ...   then "vmhwm_kb K" (peak RSS of this
    process, from /proc/self/status) and "done".
*/
:- use_module(library(semweb/rdf_db)).
:- use_module(swi_common).
:- use_module(library(semweb/rdfs)).
:- initialization(main, main).

main :-
    current_prolog_flag(argv, [Source, ClassesFile, Out, RepeatsText]),
    atom_number(RepeatsText, Repeats),
    (   file_name_extension(_, db, Source)
    ->  rdf_load_db(Source)
    ;   rdf_load(Source, [cache(false), silent(true)])
    ),
    load_files(ClassesFile, [silent(true)]),
    setup_call_cleanup(
        open(Out, write, St),
        forall(cls(K, C), one_class(St, K, C, Repeats)),
        close(St)),
    vmhwm_kb(Kb),
    format("vmhwm_kb ~w~n", [Kb]),
    format("done~n").

one_class(St, K, C, Repeats) :-
    garbage_collect,
    findall(T-Len, (between(1, Repeats, _), timed(C, T, Len)), Runs),
    pairs_keys_values(Runs, Times, [Len|_]),
    findall(I, rdfs_individual_of(I, C), L),
    sort(L, Set),
    length(Set, U),
    forall(member(I, Set), format(St, "~w\t~w~n", [K, I])),
    atomic_list_concat(Times, ' ', TimesText),
    format("cls ~w ~w ~w ~w~n", [K, Len, U, TimesText]).

timed(C, T, Len) :-
    get_time(T0),
    findall(I, rdfs_individual_of(I, C), L),
    get_time(T1),
    T is T1 - T0,
    length(L, Len).
