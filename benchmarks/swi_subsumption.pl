/*  swi_subsumption.pl: time semweb rdfs_subclass_of/2 over a fixed list of class pairs
    (plain swipl, no semrob).

    usage: swipl swi_subsumption.pl Ontology PairsFile AnswersOut Repeats

    PairsFile holds facts pair(Index, SubIRI, SuperIRI). The ontology is loaded with rdf_load/2
    (untimed), then the loop
        forall(pair(_, S, P), (rdfs_subclass_of(S, P) -> true ; true))
    is timed Repeats times with statistics(walltime). Answers (1/0, one line per pair in
    index order) are written to AnswersOut outside the timed loops. Prints one JSON line:
        {"pairs": N, "true": T, "loop_ms": [..], "load_ms": L, "vmhwm_kb": K}
*/
:- use_module(library(semweb/rdf_db)).
:- use_module(swi_common).
:- use_module(library(semweb/rdfs)).
:- use_module(library(aggregate)).
:- initialization(main, main).

main :-
    current_prolog_flag(argv, [File, PairsFile, Out, RepeatsText]),
    atom_number(RepeatsText, Repeats),
    statistics(walltime, [L0, _]),
    rdf_load(File, [cache(false), silent(true)]),
    statistics(walltime, [L1, _]),
    LoadMs is L1 - L0,
    load_files(PairsFile, [silent(true)]),
    aggregate_all(count, pair(_, _, _), N),
    findall(Ms, (between(1, Repeats, _), timed_loop(Ms)), Times),
    write_answers(Out, True),
    atomic_list_concat(Times, ', ', TimesText),
    vmhwm_kb(Kb),
    format("{\"pairs\": ~w, \"true\": ~w, \"loop_ms\": [~w], \"load_ms\": ~w, \"vmhwm_kb\": ~w}~n",
           [N, True, TimesText, LoadMs, Kb]).

timed_loop(Ms) :-
    garbage_collect,
    statistics(walltime, [W0, _]),
    forall(pair(_, S, P), ( rdfs_subclass_of(S, P) -> true ; true )),
    statistics(walltime, [W1, _]),
    Ms is W1 - W0.

write_answers(Out, True) :-
    setup_call_cleanup(
        open(Out, write, St),
        forall(pair(_, S, P),
               (   rdfs_subclass_of(S, P)
               ->  write(St, '1\n')
               ;   write(St, '0\n')
               )),
        close(St)),
    aggregate_all(count, (pair(_, S, P), once(rdfs_subclass_of(S, P))), True).
