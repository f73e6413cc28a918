"""First-party relation kinds, registered through the ``fgs_relations`` hook exactly as a
third-party package registers its own (``docs/plugins.md``)."""

from fgs_core.hookspecs import hookimpl


@hookimpl
def fgs_relations():
    from fgs_relations.kinds import first_party_kinds

    return first_party_kinds()
