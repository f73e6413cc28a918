"""Registers ``centered_on`` through forecast-gs's ``fgs_relations`` hook."""

from fgs_core.hookspecs import hookimpl


@hookimpl
def fgs_relations():
    from fgs_relation_centered.relation import CENTERED_ON

    return [CENTERED_ON]
