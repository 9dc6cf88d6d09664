/*  swi_load.pl: time SWI-Prolog semweb rdf_load/2 on one RDF/XML file (plain swipl, no semrob).

    usage: swipl swi_load.pl File [DbSnapshot]

    Times only rdf_load/2 (statistics(walltime) and cputime around the call, swipl start-up
    excluded) and prints one JSON line:
        {"load_ms": W, "cpu_ms": C, "triples": N, "save_ms": S, "vmhwm_kb": K}
    When DbSnapshot is given, the loaded graph is then saved with rdf_save_db/1 (timed apart as
    save_ms, which is not part of load_ms), so later benchmarks can reload exactly the same graph
    quickly with rdf_load_db/1.
    The RDF cache is switched off, so every run really parses the file.
*/
:- use_module(library(semweb/rdf_db)).
:- use_module(swi_common).
:- initialization(main, main).

main :-
    current_prolog_flag(argv, Argv),
    (   Argv = [File]
    ->  Db = none
    ;   Argv = [File, Db]
    ->  true
    ;   format(user_error, "usage: swipl swi_load.pl File [DbSnapshot]~n", []),
        halt(2)
    ),
    garbage_collect,
    statistics(walltime, [W0, _]),
    statistics(cputime, C0),
    rdf_load(File, [cache(false), silent(true)]),
    statistics(walltime, [W1, _]),
    statistics(cputime, C1),
    rdf_statistics(triples(N)),
    Ms is W1 - W0,
    Cpu is (C1 - C0) * 1000,
    (   Db == none
    ->  SaveMs = 0
    ;   statistics(walltime, [S0, _]),
        rdf_save_db(Db),
        statistics(walltime, [S1, _]),
        SaveMs is S1 - S0
    ),
    vmhwm_kb(Kb),
    format("{\"load_ms\": ~w, \"cpu_ms\": ~1f, \"triples\": ~w, \"save_ms\": ~w, \"vmhwm_kb\": ~w}~n",
           [Ms, Cpu, N, SaveMs, Kb]).
