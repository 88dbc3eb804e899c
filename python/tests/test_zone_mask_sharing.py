"""A ZoneMask handed to a planner is not changed under it (attack pass on issue 16's Python API).

trg.Planner(graph, map, zones=z) keeps a reference to the Python ZoneMask and plans with the GIL
released, while z.mark() (GIL held) writes the same cells from another thread, and its first
avoid mark reallocates the mask's avoid array: a data race with every plan in flight. The mask a
planner (or a build) works with must be its own: marking z afterwards either leaves the planner's
answers as they were or is refused, never changes them.
Both tests are strict xfails until the binding copies the mask (or refuses marks on a mask in use):
then they pass, strict makes that an error, and the marks must go.
"""
import os

import pytest

import trg

OLINDA = os.path.join(os.path.dirname(__file__), "..", "..", "data", "olinda_50m.tif")


def cell_of(m, x, y):
    """Row (from the north) and column of the cell holding (x, y) on the olinda map (0.05 m, y_max 50)."""
    return int((50.0 - y) / 0.05), int(x / 0.05)


def mark_or_refused(z, row, col, kind, factor=0.0):
    try:
        z.mark(row, col, kind, factor)
        return True
    except ValueError:
        return False  # a mask in use refused the change: as good as a copy


@pytest.mark.xfail(strict=True, reason="Planner(zones=z) refers to the Python ZoneMask; z.mark() changes it under the planner (a data race with GIL-released plans)")
def test_marking_a_mask_after_the_planner_took_it_does_not_change_its_plans():
    m = trg.load_map(OLINDA)
    z = trg.ZoneMask(m)
    r0, c0 = cell_of(m, 45, 45)
    z.mark(r0, c0, "keep_out")  # far from the route: the graph and plan do not depend on it
    g = trg.build(m, (10, 25), zones=z)
    planner = trg.Planner(g, m, zones=z)
    before = planner.plan((10, 25), (40, 25))
    assert before.found
    # the start's own cell turned keep-out after the planner was made
    rs, cs = cell_of(m, 10, 25)
    mark_or_refused(z, rs, cs, "keep_out")
    after = planner.plan((10, 25), (40, 25))
    assert after.found and after.status == before.status, after.message
    assert after.length == before.length


@pytest.mark.xfail(strict=True, reason="Planner(zones=z) refers to the Python ZoneMask; z.mark() changes it under the planner (a data race with GIL-released plans)")
def test_a_first_avoid_mark_after_the_planner_took_the_mask_does_not_reach_it():
    # the first avoid mark allocates the mask's avoid array (the race's worst case); the planner
    # must not see the new factor either
    m = trg.load_map(OLINDA)
    z = trg.ZoneMask(m)
    r0, c0 = cell_of(m, 45, 45)
    z.mark(r0, c0, "keep_out")
    g = trg.build(m, (10, 25), zones=z)
    planner = trg.Planner(g, m, zones=z)
    before = planner.plan((10, 25), (40, 25))
    assert before.found and max(before.segment_avoid) == 0.0
    band = [(row, col) for col in range(300, 500) for row in range(1000)]  # x 15 m to 25 m, the whole height
    for row, col in band:
        if not mark_or_refused(z, row, col, "avoid", 1000.0):
            break
    after = planner.plan((10, 25), (40, 25))
    assert after.found
    assert max(after.segment_avoid) == 0.0
    assert after.length == before.length
