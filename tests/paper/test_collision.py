"""The paper's sampled collision demo beside the exact check (error 8)."""

from __future__ import annotations

import numpy as np

from conebot.paper import paper_collision_demo


def test_paper_demo_sampled_versus_exact() -> None:
    demo = paper_collision_demo()
    assert len(demo.t) == 40
    hits = np.flatnonzero(demo.paper_hit)
    assert hits.size > 0  # the sphere does hit link 4
    # at these 40 samples the paper's points give the exact verdict...
    assert demo.differing_samples.size == 0
    # ...but the continuous check finds the contact starting between samples
    start, end, link = demo.continuous_intervals[0]
    assert link == "link4"
    first_sampled = demo.t[hits[0]]
    assert start < first_sampled - 0.05 and end > demo.t[hits[-1]]
    # and with the paper's sampling coarser (1 piece per link) a sampled verdict is wrong
    coarse = paper_collision_demo(segments_per_link=0)
    assert coarse.differing_samples.size > 0
