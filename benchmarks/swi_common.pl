/*  swi_common.pl: what the SWI-Prolog benchmark scripts share (plain swipl, no semrob). */
:- module(swi_common, [vmhwm_kb/1]).

%   Peak resident set of this process (kB), from /proc/self/status; -1 where unavailable.
%   (wait4()'s ru_maxrss would include the parent's RSS at fork time, so the script reports
%   its own high-water mark.)
vmhwm_kb(K) :-
    catch(( read_file_to_string('/proc/self/status', S, []),
            split_string(S, "\n", "", Lines),
            member(L, Lines),
            string_concat("VmHWM:", Rest, L),
            split_string(Rest, " \t", " \t", Parts),
            member(P, Parts),
            catch(number_string(K, P), _, fail)
          ), _, fail),
    !.
vmhwm_kb(-1).
