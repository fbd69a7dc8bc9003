"""Suite-wide collection hooks: how `make test` spreads the tests over its xdist workers.

`make test` runs `pytest -n auto --dist loadgroup`: every test is its own work unit, handed to
whichever worker is free, except the tests that share an expensive module- or session-scoped
fixture defined in the project (a real-data pipeline run, a rendered session, a module's
simulated set). Those go to one worker together, as one `xdist_group` per fixture (tests using
two fixtures link their groups), so the fixture runs once; xdist hands out the largest groups
first. With `--dist loadfile` a whole file went to one worker and the slowest files set the wall
time.

Without xdist (or with another --dist) the marks change nothing.
"""

from __future__ import annotations

import pytest

#: fixture scopes that outlive one test: tests sharing one of them must run in the same process
_SHARED_SCOPES = {"module", "package", "session"}


def _shared_fixtures(item: pytest.Item) -> list[str]:
    """The project's non-function-scoped fixtures that `item` uses, as "defining node id::name".

    pytest's own fixtures (tmp_path_factory and the like) are defined by plugins, whose base id
    is "", and are cheap: they do not tie a test to a worker.
    """
    info = getattr(item, "_fixtureinfo", None)
    if info is None:
        return []
    shared = []
    for name in item.fixturenames:
        defs = info.name2fixturedefs.get(name)
        if defs and defs[-1].scope in _SHARED_SCOPES and defs[-1].baseid:
            shared.append(f"{defs[-1].baseid}::{name}")
    return shared


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """One xdist_group per set of tests linked by a shared fixture (tests using two join both sets)."""
    parent: dict[str, str] = {}

    def root(key: str) -> str:
        while parent.setdefault(key, key) != key:
            key = parent[key]
        return key

    uses = [(item, _shared_fixtures(item)) for item in items]
    for _, fixtures in uses:
        for other in fixtures[1:]:
            parent[root(other)] = root(fixtures[0])
    for item, fixtures in uses:
        if fixtures:
            item.add_marker(pytest.mark.xdist_group(root(fixtures[0])))
