/*  semrob_engine: the bridge predicates semrob's Python engine calls.

    Internal to semrob (users load rules/semrob.pl instead). Every answer leaves Prolog as one
    JSON text, so a call costs one crossing of the foreign interface whatever the answer holds.
    Goals arrive as text and are parsed here (term_string/3), so Python never builds goal terms.
*/
:- module(semrob_engine,
          [ ask_json/3,        % +GoalText, +opts(Module, Limit, TimeLimit, Safe), -Json
            ask_batch_json/4,  % +GoalsText, +Module, +Safe, -Json
            consult_json/3,    % +File, +Module, -Json
            sandboxed_consult_json/3,  % +File, +Module, -Json
            unload_untrusted/1,  % +File
            untrusted_call_text/6,  % +Module, +Name, +TimeLimit, +In, -Status, -Out
            goal_safety/2,     % :Goal, -Problem
            qcompile_json/3,   % +File, +Module, -Json
            stop_watchdog/0,
            term_json/2        % +Term, -JsonTerm
          ]).
:- use_module(library(http/json)).
:- use_module(library(sandbox)).
:- use_module(library(time)).
:- use_module(library(lists)).
:- use_module(library(apply)).

:- thread_local collecting/0, collected/3.

%!  ask_json(+GoalText, +Options, -Json) is det.
%
%   Options is opts(Module, Limit, TimeLimit, Safe). Parse GoalText in Module, run it for at
%   most Limit solutions and TimeLimit seconds (0 = no time limit), and describe the outcome as
%   one JSON string: {"status":"ok","answers":[{Var:Value,...}],"truncated":Bool} or
%   {"status":"syntax_error"|"unsafe"|"timeout"|"error","message":Text,...}.
ask_json(GoalText, opts(Module, Limit, TimeLimit, Safe), Json) :-
    catch(ask_answer(GoalText, Module, Limit, TimeLimit, Safe, Answer), E, error_dict(E, Answer)),
    (   string(Answer)
    ->  Json = Answer
    ;   json_literals(Opts),
        with_output_to(string(Json), json_write_dict(current_output, Answer, [width(0)|Opts]))
    ).

% JSON true, false and null are written only for @(true), @(false) and @(null), so the atoms true, false and
% null a goal binds come back as the strings they are.
json_literals([true(@(true)), false(@(false)), null(@(null))]).

ask_answer(GoalText, Module, Limit, TimeLimit, Safe, Answer) :-
    (   parse_goal(GoalText, Module, Goal, Bindings, SyntaxError)
    ->  (   nonvar(SyntaxError)
        ->  Answer = SyntaxError
        ;   check_safe(Safe, Module, Goal, Unsafe),
            (   nonvar(Unsafe)
            ->  Answer = Unsafe
            ;   Bindings == []
            ->  ground_answer(Module:Goal, Limit, TimeLimit, Answer)
            ;   Limit1 is Limit + 1,
                run_bounded(TimeLimit,
                            findall(Bindings, limit(Limit1, Module:Goal), Solutions)),
                truncate(Solutions, Limit, Kept, Truncated),
                maplist(bindings_json, Kept, Answers),
                json_bool(Truncated, T),
                Answer = _{status: ok, answers: Answers, truncated: T}
            )
        )
    ;   Answer = _{status: syntax_error, message: "empty goal"}
    ).

% A goal without named variables answers only how many times it is true; the JSON is
% written directly, which keeps yes/no questions (the commonest kind) cheap.
ground_answer(Goal, Limit, TimeLimit, Json) :-
    Limit1 is Limit + 1,
    run_bounded(TimeLimit, findall(x, limit(Limit1, Goal), Xs)),
    truncate(Xs, Limit, Kept, Truncated),
    (   Kept == []
    ->  format(string(Json), '{"status":"ok","answers":[],"truncated":~w}', [Truncated])
    ;   Kept = [_]
    ->  format(string(Json), '{"status":"ok","answers":[{}],"truncated":~w}', [Truncated])
    ;   length(Kept, N),
        findall("{}", between(1, N, _), Objs),
        atomic_list_concat(Objs, ',', Inner),
        format(string(Json), '{"status":"ok","answers":[~w],"truncated":~w}', [Inner, Truncated])
    ).

json_bool(true, @(true)).
json_bool(false, @(false)).

truncate(List, Limit, Kept, Truncated) :-
    length(List, N),
    (   N > Limit
    ->  Truncated = true, length(Kept, Limit), append(Kept, _, List)
    ;   Truncated = false, Kept = List
    ).

parse_goal(Text, Module, Goal, Bindings, SyntaxError) :-
    catch(term_string(Goal, Text, [variable_names(Bindings), module(Module)]),
          error(syntax_error(What), Context),
          syntax_dict(What, Context, Text, SyntaxError)),
    (   nonvar(SyntaxError) -> true ; nonvar(Goal), Goal \== end_of_file ).  % "" reads as that

syntax_dict(What, Context, _Text, _{status: syntax_error, message: Msg, position: Pos}) :-
    format(string(Msg), "~w", [What]),
    (   Context = string(_, Pos0), integer(Pos0) -> Pos = Pos0 ; Pos = @(null) ).

% Safe mode: library(sandbox) must accept the goal, and the goal may not change the database
% (sandbox allows asserting into dynamic predicates; a remote client must not).
check_safe(_, _, Goal, Unsafe) :-
    % Even an unsafe ask answers: halt/0,1 would end semrob itself, without a word.
    calls_halt(Goal),
    !,
    Unsafe = _{status: unsafe, message: "halt would end semrob's process"}.
check_safe(false, _, _, _) :- !.
check_safe(true, Module, Goal, Unsafe) :-
    (   modifies_database(Goal, Culprit)
    ->  format(string(Msg), "~w changes the database", [Culprit]),
        Unsafe = _{status: unsafe, message: Msg}
    ;   catch(( safe_goal(Module:Goal) -> true
              ; Unsafe = _{status: unsafe, message: "goal is not safe"} ),
              E,
              ( message_text(E, Msg), Unsafe = _{status: unsafe, message: Msg} ))
    ).

% halt/0,1 as a goal, through the control constructs and common meta-calls (a halt built at
% run time is not seen: an unsafe ask runs what it is given). Called on a bound goal; the
% clauses and control/2 are indexed on their first argument, so an ordinary goal costs a
% lookup or two (ask_batch checks every goal it is given).
calls_halt(halt).
calls_halt(halt(_)).
calls_halt(_:G) :- nonvar(G), calls_halt(G).
calls_halt(G) :-
    compound(G),
    compound_name_arity(G, Name, Arity),
    control(Name, Arity),
    arg(_, G, Sub),
    nonvar(Sub),
    calls_halt(Sub).

control(',', 2).
control(;, 2).
control(->, 2).
control(*->, 2).
control(\+, 1).
control(call, _).
control(once, 1).
control(ignore, 1).
control(findall, 3).
control(findall, 4).
control(forall, 2).
control(aggregate_all, 3).
control(catch, 3).
control(setup_call_cleanup, 3).
control(call_cleanup, 2).
control(limit, 2).
control(time, 1).

modifies_database(Goal, Name/Arity) :-
    sub_term(Sub, Goal),
    compound(Sub),
    compound_name_arity(Sub, Name, Arity),
    database_changing(Name),
    !.

database_changing(Name) :-
    memberchk(Name, [assert, asserta, assertz, retract, retractall, abolish, erase, recorda,
                     recordz, flag, nb_setval, b_setval, set_prolog_flag, op]).

%   Time limits are kept by a watchdog thread instead of call_with_time_limit/2: the owner
%   thread only writes its deadline (ms) into a flag before the goal and clears it after, where
%   setting up and removing an alarm costs several microseconds a call. The watchdog looks every
%   20 ms and, past the deadline, signals the owner thread; the handler throws only if that same
%   deadline is still set, so a late signal never stops a later goal early. Goal is always
%   deterministic here (a findall/3), so catch/3 suffices to clear the deadline.
run_bounded(TimeLimit, Goal) :-
    (   TimeLimit =< 0
    ->  call(Goal)
    ;   ensure_watchdog,
        get_time(Now),
        Deadline is integer((Now + TimeLimit) * 1000),
        flag(semrob_deadline, _, Deadline),
        catch(Goal, E, true),
        flag(semrob_deadline, _, 0),
        (   var(E) -> true ; throw(E) )
    ).

:- dynamic owner/1, watchdog_running/0.

ensure_watchdog :-
    watchdog_running,
    !.
ensure_watchdog :-
    thread_self(Me),
    retractall(owner(_)),
    assertz(owner(Me)),
    thread_create(watchdog_loop(-1), _, [alias(semrob_watchdog)]),
    assertz(watchdog_running).

watchdog_loop(Signalled) :-
    (   thread_get_message(semrob_watchdog, stop, [timeout(0.02)])
    ->  true
    ;   flag(semrob_deadline, Deadline, Deadline),
        get_time(Now),
        (   Deadline > 0, Now * 1000 > Deadline, Deadline \== Signalled, owner(Owner)
        ->  catch(thread_signal(Owner, semrob_engine:expire(Deadline)), _, true),
            watchdog_loop(Deadline)
        ;   watchdog_loop(Signalled)
        )
    ).

expire(Deadline) :-
    flag(semrob_deadline, Deadline, Deadline),
    !,
    throw(time_limit_exceeded).
expire(_).

%!  stop_watchdog is det.
%
%   Stop the watchdog thread (semrob calls this at exit so SWI-Prolog shuts down cleanly).
stop_watchdog :-
    (   retract(watchdog_running)
    ->  catch(thread_send_message(semrob_watchdog, stop), _, true),
        catch(thread_join(semrob_watchdog, _), _, true)
    ;   true
    ).

error_dict(time_limit_exceeded, _{status: timeout, message: "time limit exceeded"}) :- !.
error_dict(error(syntax_error(What), Context), Dict) :- !,
    syntax_dict(What, Context, "", Dict).
error_dict(E, _{status: error, message: Msg, error: J}) :-
    asker_error(E, Told),
    message_text(Told, Msg),
    term_json(E, J).

% An error raised by the asked goal itself names as its context the predicate that called it:
% the limit/2 (or batch_goal/4) every goal is run inside, or the meta-call of a conjunction.
% Those are semrob's wrapping, not the asker's program: the message is told without them.
asker_error(error(Formal, context(Pred, Extra)), error(Formal, context(_, Extra))) :-
    nonvar(Pred),
    wrapping_predicate(Pred),
    !.
asker_error(E, E).

wrapping_predicate(solution_sequences:limit/2).
wrapping_predicate(semrob_engine:batch_goal/4).
wrapping_predicate(system:'<meta-call>'/1).
wrapping_predicate('<meta-call>'/1).

message_text(E, Msg) :-
    (   catch(message_to_codes(E, Codes), _, fail)
    ->  string_codes(Msg, Codes)
    ;   format(string(Msg), "~q", [E])
    ).

message_to_codes(E, Codes) :-
    '$messages':translate_message(E, Lines, []),
    with_output_to(codes(Codes), print_message_lines(current_output, '', Lines)).

bindings_json(Bindings, Dict) :-
    findall(Name-J, (member(Name=Value, Bindings), \+ sub_atom(Name, 0, _, _, '_'),
                     term_json(Value, J)), Pairs),
    dict_pairs(Dict, _, Pairs).

%!  term_json(+Term, -Json) is det.
%
%   Atoms and strings become JSON strings, numbers numbers, lists arrays, unbound variables
%   {"var": Name} and compound terms {"functor": Name, "args": [...]}.
term_json(V, _{var: Name}) :- var(V), !, format(string(Name), "~w", [V]).
term_json(A, A) :- atom(A), !.
term_json(S, S) :- string(S), !.
term_json(N, N) :- integer(N), !.
term_json(F, J) :- float(F), !, ( F =:= F, abs(F) =\= inf -> J = F ; format(string(J), "~w", [F]) ).
term_json(N, J) :- number(N), !, format(string(J), "~w", [N]).
term_json([], []) :- !.
term_json(L, J) :- is_list(L), !, maplist(term_json, L, J).
term_json(T, _{functor: Name, args: Args}) :-
    compound_name_arguments(T, Name, Args0),
    maplist(term_json, Args0, Args).

%!  ask_batch_json(+GoalsText, +Module, +Safe, -Json) is det.
%
%   GoalsText holds goals separated by NUL characters. Each is parsed on its own (variables
%   never leak between goals) and run once; the answer is a JSON array with, per goal, the
%   bindings of its first solution, false, or an {"status": ...} object for an error.
ask_batch_json(GoalsText, Module, Safe, Json) :-
    split_string(GoalsText, "\u0000", "", Texts),
    batch_all(Texts, Module, Safe, Pieces),
    atomic_list_concat(Pieces, ',', Inner),
    atomic_list_concat(['[', Inner, ']'], Json).

% Each piece is JSON text: false and {} (the common answers) are written as constants, and the
% common path (a goal that parses, in unsafe mode) avoids every step it does not need.
batch_all([], _, _, []).
batch_all([Text|Texts], Module, Safe, [Piece|Pieces]) :-
    batch_one(Module, Safe, Text, Piece),
    batch_all(Texts, Module, Safe, Pieces).

batch_one(Module, Safe, Text, Piece) :-
    catch(batch_goal(Module, Safe, Text, Result), E, (error_dict(E, D), dict_json(D, Result))),
    (   atom(Result) -> Piece = Result
    ;   json_literals(Opts),
        with_output_to(string(Piece), json_write(current_output, Result, [width(0)|Opts]))
    ).

batch_goal(Module, false, Text, Result) :-
    term_string(Goal, Text, [variable_names(Bindings), module(Module)]),  % errors: error_dict
    nonvar(Goal),
    !,
    check_safe(false, Module, Goal, Unsafe),
    (   nonvar(Unsafe)
    ->  dict_json(Unsafe, Result)
    ;   Module:Goal
    ->  batch_bindings(Bindings, Result)
    ;   Result = false
    ).
batch_goal(Module, Safe, Text, Result) :-
    (   parse_goal(Text, Module, Goal, Bindings, SyntaxError)
    ->  (   nonvar(SyntaxError)
        ->  dict_json(SyntaxError, Result)
        ;   check_safe(Safe, Module, Goal, Unsafe),
            (   nonvar(Unsafe)
            ->  dict_json(Unsafe, Result)
            ;   Module:Goal
            ->  batch_bindings(Bindings, Result)
            ;   Result = false
            )
        )
    ;   Result = json([status=syntax_error, message="empty goal"])
    ).

batch_bindings([], '{}') :- !.
batch_bindings(Bindings, Result) :-
    findall(Name=J, (member(Name=Value, Bindings), \+ sub_atom(Name, 0, _, _, '_'),
                     term_json(Value, J0), json_classic(J0, J)), Pairs),
    (   Pairs == [] -> Result = '{}' ; Result = json(Pairs) ).

dict_json(D, json(Pairs)) :-
    dict_pairs(D, _, KVs),
    findall(K=V, (member(K-V0, KVs), json_classic(V0, V)), Pairs).

json_classic(D, J) :- is_dict(D), !, dict_json(D, J).
json_classic(L, J) :- is_list(L), !, maplist(json_classic, L, J).
json_classic(X, X).

%!  consult_json(+File, +Module, -Json) is det.
%
%   Load File in the context of Module (a module file's exports go there) and report errors and warnings as
%   data: {"ok":Bool,"errors":[{"file","line","column","message"}],"warnings":[...]}.
consult_json(File, Module, Json) :-
    collecting_json(Module:load_files(File, [if(true)]), Json).

%!  sandboxed_consult_json(+File, +Module, -Json) is det.
%
%   As consult_json/3 for a file from elsewhere (an exported rules module), reported the same
%   way. The file is read first and loaded only if it is clauses of a new module: it begins
%   with :- module(Name, Exports) for a module that does not exist here (or was this file's),
%   and has no other directive and no term or goal expansion. A file without a module, or one
%   that takes the name of a module without a file (prolog, user), would put clauses into hooks
%   that run outside the sandbox; a directive runs at load time, where a loop cannot be
%   interrupted. library(sandbox) then refuses clauses for other modules, and the Prolog flags
%   it lets a file set are put back. It imports nothing, so two such modules never clash.
sandboxed_consult_json(File, Module, Json) :-
    % The file is read once: the text checked is the text loaded, so a file swapped between
    % the check and the load cannot slip past the check.
    catch(read_file_to_string(File, Text, [encoding(utf8)]), E, true),
    (   nonvar(E)
    ->  message_text(E, Message),
        untrusted_problem_json(File, @(null), Message, Json)
    ;   untrusted_text_problem(Text, File, Line, Problem)
    ->  untrusted_problem_json(File, Line, Problem, Json)
    ;   with_flags_kept(
            setup_call_cleanup(
                open_string(Text, In),
                collecting_json(Module:load_files(File, [stream(In), if(true), sandboxed(true),
                                                         imports([])]),
                                Json),
                close(In)))
    ).

untrusted_problem_json(File, Line, Problem, Json) :-
    retractall(collected(_, _, _)),
    assertz(collected(error, _{file: File, line: Line, column: @(null), message: Problem},
                      untrusted)),
    collected_json(Json).

untrusted_text_problem(Text, File, Line, Problem) :-
    catch(setup_call_cleanup(open_string(Text, In),
                             untrusted_terms_problem(In, File, 0, Line, Problem),
                             close(In)),
          E,
          ( message_text(E, Problem), Line = @(null) )).

untrusted_terms_problem(In, File, Index, Line, Problem) :-
    catch(read_term(In, Term, [term_position(Pos)]), error(syntax_error(_), _), fail),
    Term \== end_of_file,
    stream_position_data(line_count, Pos, Line0),
    (   untrusted_term_problem(Index, Term, File, Problem0)
    ->  Line = Line0, Problem = Problem0
    ;   Next is Index + 1,
        untrusted_terms_problem(In, File, Next, Line, Problem)
    ).
untrusted_terms_problem(In, File, 0, 1, Problem) :-  % empty, or unreadable from the start
    \+ ( catch(read_term(In, _, []), _, fail) ),
    untrusted_term_problem(0, end_of_file, File, Problem).

untrusted_term_problem(0, Term, File, Problem) :- !,
    (   Term = (:- module(M, _))
    ->  module_name_problem(M, File, Problem)
    ;   Problem = "not a module file (it must begin with :- module(Name, Exports))"
    ).
untrusted_term_problem(_, (:- _), _, "a directive: only the module declaration may be one") :- !.
untrusted_term_problem(_, (?- _), _, "a directive: only the module declaration may be one") :- !.
untrusted_term_problem(_, Clause, _, Problem) :-
    clause_head(Clause, Head),
    callable(Head),
    functor(Head, Name, Arity),
    memberchk(Name/Arity, [term_expansion/2, term_expansion/4, goal_expansion/2,
                           goal_expansion/4]),
    format(string(Problem), "defines ~w/~w, which would run while the file loads",
           [Name, Arity]).

clause_head((Head :- _), H) :- !, unqualified(Head, H).
clause_head((Head --> _), H) :- !, unqualified(Head, H).
clause_head(Head, H) :- unqualified(Head, H).

unqualified(Head, H) :- nonvar(Head), Head = _:H0, !, unqualified(H0, H).
unqualified(H, H).

module_name_problem(M, _, "the module name is not an atom") :- \+ atom(M), !.
module_name_problem(M, File, Problem) :-
    current_module(M),
    \+ module_property(M, file(File)),
    \+ released_module(M),
    !,
    format(string(Problem), "module ~q already exists here", [M]).
module_name_problem(M, _, Problem) :-
    absolute_file_name(library(M), _, [file_type(prolog), access(read), file_errors(fail)]),
    format(string(Problem), "module ~q is the name of a library", [M]).

%!  unload_untrusted(+File) is det.
%   Unload a file loaded by sandboxed_consult_json/3. SWI-Prolog keeps its module, empty and
%   tied to no file; it is remembered as released, so another untrusted file may define a
%   module of that name again (any other module that exists is still refused).
unload_untrusted(File) :-
    forall(module_property(M, file(File)), assertz_released(M)),
    unload_file(File).

released_module(M) :-
    released(M),
    \+ module_property(M, file(_)).

:- dynamic released/1.

assertz_released(M) :- ( released(M) -> true ; assertz(released(M)) ).

% The flags library(sandbox) allows a sandboxed goal to set (sandbox:safe_prolog_flag/2).
kept_flags(Flags) :-
    findall(F-V, ( clause(sandbox:safe_prolog_flag(F, _), _), current_prolog_flag(F, V) ),
            Flags0),
    sort(Flags0, Flags).

with_flags_kept(Goal) :-
    kept_flags(Flags),
    setup_call_cleanup(true, Goal,
                       forall(member(F-V, Flags), catch(set_prolog_flag(F, V), _, true))).

%!  untrusted_call_text(+Module, +Name, +TimeLimit, +In, -Status, -Out) is det.
%
%   Call Module:Name(In, Out) of a module loaded by sandboxed_consult_json/4 for at most
%   TimeLimit seconds, putting back the flags it may set. Status is ok (Out the answer, a
%   string or an atom), or timeout, failed or error (Out a message).
untrusted_call_text(Module, Name, TimeLimit, In, Status, Out) :-
    Goal =.. [Name, In, Out0],
    with_flags_kept(( catch(run_bounded(TimeLimit, Module:Goal), E, true) -> true
                    ; E = failed )),
    (   var(E), ( string(Out0) ; atom(Out0) ) -> Status = ok, Out = Out0
    ;   var(E), var(Out0) -> Status = error, Out = "left its answer unbound, not a text"
    ;   var(E)
    ->  % A list or a number would reach Python as no text at all: say what came instead.
        Status = error,
        format(string(Out), "answered ~W, not a text", [Out0, [max_depth(5), quoted(true)]])
    ;   E == failed -> Status = failed, Out = "failed"
    ;   E == time_limit_exceeded
    ->  Status = timeout, format(string(Out), "no answer within ~w s", [TimeLimit])
    ;   Status = error, message_text(E, Out)
    ).

%!  goal_safety(:Goal, -Problem:string) is det.
%
%   Problem is "" when library(sandbox) proves that Goal, and all it can reach, only computes
%   (no files, processes, flags or other modules' code), else the reason it cannot.
goal_safety(Goal, Problem) :-
    catch(( safe_goal(Goal) -> Problem = "" ; Problem = "it is not provably safe" ),
          E,
          message_text(E, Problem)).

%!  qcompile_json(+File, +Module, -Json) is det.
%
%   Compile File to File.qlf (SWI-Prolog's quick-load format) and load it, reporting as
%   consult_json/3 does. Loading the .qlf later is some thirty times faster than the source.
qcompile_json(File, Module, Json) :-
    collecting_json(Module:qcompile(File), Json).

collecting_json(Goal, Json) :-
    retractall(collected(_, _, _)),
    setup_call_cleanup(
        assertz(collecting),
        catch(Goal, E, record_exception(E)),
        retractall(collecting)),
    collected_json(Json).

collected_json(Json) :-
    findall(D, collected(error, D, _), Errors),
    findall(D, collected(warning, D, _), Warnings),
    ( Errors == [] -> Ok = @(true) ; Ok = @(false) ),
    json_literals(Opts),
    with_output_to(string(Json),
                   json_write_dict(current_output,
                                   _{ok: Ok, errors: Errors, warnings: Warnings}, [width(0)|Opts])).

record_exception(E) :-
    message_text(E, Msg),
    location(E, F, L, C),
    assertz(collected(error, _{file: F, line: L, column: C, message: Msg}, E)).

% An error's context may be unbound (sandbox refusals leave it so); it must not be bound here,
% or the location would be variables, which JSON cannot carry.
location(error(_, Context), F, L, C) :- nonvar(Context), Context = file(F, L, C, _), !.
location(error(_, Context), @(null), L, C) :- nonvar(Context), Context = stream(_, L, C, _), !.
location(_, @(null), @(null), @(null)).

:- multifile user:message_hook/3.
user:message_hook(Term, Kind, Lines) :-
    collecting,
    memberchk(Kind, [error, warning]),
    with_output_to(string(Msg0), print_message_lines(current_output, '', Lines)),
    normalize_space(string(Msg), Msg0),
    hook_location(Term, F, L, C),
    assertz(collected(Kind, _{file: F, line: L, column: C, message: Msg}, Term)).

hook_location(error(_, Context), F, L, C) :- nonvar(Context), Context = file(F, L, C, _), !.
hook_location(_, F, L, C) :-
    (   source_location(F, L) -> C = @(null) ; F = @(null), L = @(null), C = @(null) ).
