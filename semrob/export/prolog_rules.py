"""A learned activity model as a Prolog module file that plain ``swipl`` loads without semrob.

One clause per rule, in the model's order; object tests are ``subclass_of(Object, Class)``
against the knowledge base's closure facts (``semrob_kb:kb_subclass/2`` for full IRIs,
``semrob:subclass_of/2`` of rules/semrob.pl for ``Prefix:Local`` names; where neither is
loaded the file still loads and answers, with nothing a kind of anything); a single motion
value is a constant in the clause head, so SWI-Prolog indexes the clauses by it; the rules'
training support, and the rules as data for the knowledge-base fallback, are kept as facts;
a header says where the model came from. All Prolog text is built by
:mod:`semrob.prolog.terms`, the one place semrob quotes atoms.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from datetime import datetime, timezone

from semrob.learn.activity import GRANULAR, NONE, ActivityRecogniser, Rule, check_fitted
from semrob.prolog import terms

MODULE = "semrob_activity_model"


def _object_test(step: str, attribute: str, variable: str, values: Sequence[str]) -> str:
    return (f"object_in({terms.atom(step)}, {terms.atom(attribute)}, {variable}, "
            f"{terms.term(list(values))})")


def _clause(head: str, index: int, rule: Rule, variables: dict[str, str]) -> str:
    tests = []
    # Arguments the rule does not test are anonymous, so swipl warns of no singletons.
    variables = {a: (v if a in rule.conditions else "_" + v) for a, v in variables.items()}
    for attribute, values in rule.conditions.items():
        var = variables[attribute]
        if attribute == "motion" and len(values) == 1:
            # A constant in the head: SWI-Prolog's JIT index then picks the clauses by motion.
            variables[attribute] = terms.atom(values[0])
        elif attribute == "motion":
            tests.append(f"memberchk({var}, {terms.term(list(values))})")
        else:
            tests.append(_object_test(rule.step, attribute, var, values))
    args = ", ".join([str(index)] + [variables[a] for a in variables] + [terms.atom(rule.activity)])
    body = ",\n    ".join(tests) if tests else "true"
    return f"{head}({args}) :-\n    {body}."


def module_of(text: str) -> str | None:
    """The module name a rules file :func:`to_prolog` wrote declares, or None."""
    found = _MODULE_LINE.search(text[:4096])
    return found.group(1) if found else None


_MODULE_LINE = re.compile(r"^:- module\('?([a-z][A-Za-z0-9_]*)'?,", re.M)


def to_prolog(model: ActivityRecogniser, *, module: str = MODULE) -> str:
    """The module text: ``activity/4``, ``basic_activity/5``, ``granular_activity/4``,
    ``rule_support/3``."""
    check_fitted(model)
    when = datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
    # The header's text comes from the model file and folder names: it must not end its line.
    labelled = [terms.comment(f"% Labelled: {label.source}, {label.hand} {label.start:g}-"
                              f"{label.end:g} s, {label.activity}.") for label in model.labels_]
    lines = [
        terms.comment(f"% Activity rules learned by semrob (C4.5, J48-faithful; -C "
                      f"{model.confidence} -M {model.min_leaf}), written at {when}."),
        terms.comment(f"% Source: {model.source_ or 'unspecified'}. Objects generalised to "
                      f"{model.level}."),
        *labelled,
        "% Object tests use the knowledge base's subsumption closure (semrob_kb:kb_subclass/2,",
        "% which semrob:subclass_of/2 reads too).",
        f":- module({terms.atom(module)}, [activity/4, activity_batch/2, basic_activity/5,",
        "                                  granular_activity/4, rule_support/3]).",
        "",
        "%!  activity(+Motion, +ActedOn, +InHand, -Activity) is semidet.",
        "%   The basic activity; when it is GranularActivity, the granular one if a rule fits.",
        "activity(Motion, ActedOn0, InHand0, Activity) :-",
        "    object_iri(ActedOn0, ActedOn),",
        "    object_iri(InHand0, InHand),",
        "    (   basic_activity(_, Motion, ActedOn, InHand, Basic0)",
        "    ->  Basic = Basic0",
        "    ;   fallback_rule(basic, Motion, ActedOn, InHand, Index),",
        "        rule_head(Index, basic, Basic)",
        "    ),",
        "    !,",
        f"    (   Basic == {terms.atom(GRANULAR)},",
        "        (   granular_activity(_, ActedOn, InHand, Granular0)",
        "        ->  Granular = Granular0",
        "        ;   fallback_rule(granular, Motion, ActedOn, InHand, Index2),",
        "            rule_head(Index2, granular, Granular)",
        "        )",
        "    ->  Activity = Granular",
        "    ;   Activity = Basic",
        "    ).",
        "activity(_, _, _, unknown).",
        "",
        "%   The knowledge-base fallback, where no rule of a step fits: an object of class X passes",
        "%   a rule's class C at the cost of the most specific class P above both, strictly below",
        "%   the model's level (cost: how many classes P covers); the least total cost wins, the",
        "%   first rule on ties. semrob's compiled path answers the same.",
        "%   fallback_class/2: the classes a step's rules test other than the level, without",
        "%   which nothing can be generalised to fit (so most states skip the search).",
        "fallback_rule(Step, Motion, ActedOn, InHand, Index) :-",
        "    once(fallback_class(Step, _)),",
        "    catch(findall(Cost-I, fallback_cost(Step, Motion, ActedOn, InHand, I, Cost), Pairs),",
        "          error(existence_error(_, _), _), fail),  % no knowledge base loaded",
        "    msort(Pairs, [_-Index|_]).",
        "",
        "fallback_cost(Step, Motion, ActedOn, InHand, I, Cost) :-",
        "    rule_head(I, Step, _),",
        "    (   Step == basic -> rule_motion(I, Motion) ; true ),",
        "    test_cost(I, acted_on, ActedOn, C1),",
        "    test_cost(I, in_hand, InHand, C2),",
        "    Cost is C1 + C2.",
        "",
        "test_cost(I, Attribute, Value, Cost) :-",
        "    (   rule_test(I, Attribute, Values)",
        "    ->  rule_head(I, Step, _),",
        "        value_cost(Step, Attribute, Value, Values, Cost)",
        "    ;   Cost = 0",
        "    ).",
        "",
        f"value_cost(_, _, {terms.atom(NONE)}, Values, 0) :- !, "
        f"memberchk({terms.atom(NONE)}, Values).",
        "value_cost(Step, Attribute, Object, Values, 0) :-",
        "    object_in(Step, Attribute, Object, Values), !.",
        "value_cost(_, _, Object, Values, Cost) :-",
        "    atom(Object),",
        "    model_level(Level),",
        "    semrob_kb:kb_subclass(Object, Level),  % else all it could become is above it",
        "    findall(N, ( member(Class, Values),",
        f"                 Class \\== {terms.atom(NONE)},",
        "                 semrob_kb:kb_subclass(Class, Above),  % a rule's class: few of them",
        "                 semrob_kb:kb_subclass(Object, Above),",
        "                 semrob_kb:kb_subclass(Above, Level),",
        "                 \\+ semrob_kb:kb_subclass(Level, Above),",
        "                 cover(Above, N)",
        "               ), Costs),",
        "    Costs \\== [],",
        "    min_list(Costs, Cost).",
        "",
        "% How many classes Above covers, itself included, equivalent names counted once:",
        "% semrob's fact module has them counted (kb_cover/2); a closure alone is counted here.",
        "cover(Above, N) :-",
        "    (   catch(semrob_kb:kb_cover(Above, N0), error(existence_error(_, _), _), fail)",
        "    ->  N = N0",
        "    ;   closure_cover(Above, N)",
        "    ).",
        "",
        "closure_cover(Above, N) :-",
        "    findall(Kind, ( semrob_kb:kb_subclass(Sub, Above),",
        "                    findall(E, ( semrob_kb:kb_subclass(Sub, E),",
        "                                 semrob_kb:kb_subclass(E, Sub) ), Names),",
        "                    msort(Names, [Kind|_])",
        "                  ), Kinds),",
        "    sort(Kinds, Distinct),",
        "    length(Distinct, N).",
        "",
        "%!  activity_batch(+States:string, -Activities:string) is det.",
        "%   States: one 'Motion ActedOn InHand' line per state; the activities, one per line.",
        "activity_batch(States, Activities) :-",
        "    split_string(States, \"\\n \", \"\", Fields),",
        "    batch_answers(Fields, Answers),",
        "    atomic_list_concat(Answers, '\\n', Activities).",
        "",
        "batch_answers([], []).",
        "batch_answers([M, A, H|Rest], [Activity|Answers]) :-",
        "    atom_string(Motion, M), atom_string(ActedOn, A), atom_string(InHand, H),",
        "    activity(Motion, ActedOn, InHand, Activity),",
        "    batch_answers(Rest, Answers).",
        "",
        "%   An object passes a rule's class C when it is a kind of C and of no class strictly",
        "%   below C that the step's rules test for it elsewhere (tested_class/3): the tree split",
        "%   on the classes as they were, so the branch of the more specific class takes it.",
        f"object_in(_, _, {terms.atom(NONE)}, Values) :- !, memberchk({terms.atom(NONE)}, Values).",
        "object_in(Step, Attribute, Object, Values) :-",
        "    member(Class, Values),",
        f"    Class \\== {terms.atom(NONE)},",
        "    kb_subclass_of(Object, Class),",
        "    \\+ ( tested_class(Step, Attribute, Below),",
        "          \\+ memberchk(Below, Values),",
        "          kb_subclass_of(Object, Below),",
        "          kb_subclass_of(Below, Class),",
        "          \\+ kb_subclass_of(Class, Below) ),",
        "    !.",
        "",
        "% A Prefix:Local name as its full IRI, where rules/semrob.pl is loaded to expand it, so",
        "% the rules and the fallback read both spellings alike.",
        "object_iri(Object, IRI) :-",
        "    compound(Object),",
        "    catch(semrob:iri(Object, IRI0), error(existence_error(_, _), _), fail),",
        "    atom(IRI0),",
        "    !,",
        "    IRI = IRI0.",
        "object_iri(Object, Object).",
        "",
        "% The knowledge base's subsumption, where its facts are loaded (semrob loads them; in a",
        "% plain swipl, `semrob export facts.pl` writes them); without them a class is still a",
        "% kind of itself, and of nothing else.",
        "% Full IRIs go straight to the closure facts; Prefix:Local names through semrob's",
        "% subclass_of/2 (rules/semrob.pl), called by its module so a sandbox can follow it.",
        "kb_subclass_of(Object, Class) :-",
        "    atom(Object),",
        "    !,",
        "    catch(semrob_kb:kb_subclass(Object, Class), error(existence_error(_, _), _),",
        "          Object == Class).",
        "kb_subclass_of(Object, Class) :-",
        "    catch(semrob:subclass_of(Object, Class), error(existence_error(_, _), _), fail).",
        ""]
    basic_vars = {"motion": "Motion", "acted_on": "ActedOn", "in_hand": "InHand"}
    granular_vars = {"acted_on": "ActedOn", "in_hand": "InHand"}
    support = []
    facts: dict[str, list[str]] = {
        "model_level": [terms.term(terms.compound("model_level", model.level)) + "."],
        "rule_head": [], "rule_motion": [], "rule_test": [], "tested_class": []}
    for index, rule in enumerate(model.rules_):
        if rule.step == "basic":
            lines.append(_clause("basic_activity", index, _complete(rule, basic_vars),
                                 basic_vars))
        else:
            lines.append(_clause("granular_activity", index, _complete(rule, granular_vars),
                                 granular_vars))
        support.append(terms.term(terms.compound("rule_support", index, rule.support,
                                                 rule.errors)) + ".")
        facts["rule_head"].append(terms.term(terms.compound("rule_head", index, rule.step,
                                                            rule.activity)) + ".")
        if rule.step == "basic":
            motions = rule.conditions.get("motion")
            facts["rule_motion"] += (
                [terms.term(terms.compound("rule_motion", index, m)) + "." for m in motions]
                if motions is not None else [f"rule_motion({index}, _).  % any motion"])
        for attribute, values in rule.conditions.items():
            if attribute != "motion":
                facts["rule_test"].append(terms.term(terms.compound(
                    "rule_test", index, attribute, list(values))) + ".")
    # A table with no rows still gets a clause (one that fails), so the module defines every
    # predicate it exports or calls: a model whose rules test no object, or have no rules.
    if not any(r.step == "basic" for r in model.rules_):
        lines.append(_no_rows("basic_activity", 5))
    if not any(r.step == "granular" for r in model.rules_):
        lines.append(_no_rows("granular_activity", 4))
    support = support or [_no_rows("rule_support", 3)]
    facts["tested_class"] = [
        terms.term(terms.compound("tested_class", step, attribute, value)) + "."
        for step, attribute, value in sorted({
            (rule.step, attribute, value) for rule in model.rules_
            for attribute, values in rule.conditions.items() if attribute != "motion"
            for value in values if value != NONE})]
    for name, arity in (("rule_head", 3), ("rule_motion", 2), ("rule_test", 3),
                        ("tested_class", 3)):
        facts[name] = facts[name] or [_no_rows(name, arity)]
    tested = sorted({(rule.step, value) for rule in model.rules_
                     for attribute, values in rule.conditions.items() if attribute != "motion"
                     for value in values if value not in (NONE, model.level)})
    facts["fallback_class"] = ([terms.term(terms.compound("fallback_class", step, value)) + "."
                                for step, value in tested]
                               or ["fallback_class(_, _) :- fail."])
    data = [line for name in facts for line in facts[name]]
    lines += ["", *support, "", "% The rules as data, for the fallback.", *data, ""]
    return "\n".join(lines)


def _no_rows(name: str, arity: int) -> str:
    return f"{name}({', '.join(['_'] * arity)}) :- fail."


def _complete(rule: Rule, variables: dict[str, str]) -> Rule:
    """The rule with its conditions in the head's argument order (absent = no test)."""
    ordered = {a: rule.conditions[a] for a in variables if a in rule.conditions}
    return Rule(rule.step, ordered, rule.activity, rule.support, rule.errors)
