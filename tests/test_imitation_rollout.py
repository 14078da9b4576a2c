"""benchmarks/imitation_rollout.py picks the clips it is asked for and names how each ended."""

import pytest

from benchmarks.imitation_rollout import choose_clips, how_it_ended

NAMES = ["proc_0_0000_walk", "proc_0_0001_pick", "proc_0_0002_walk", "proc_0_0003_pick_carry"]
KINDS = ["walk", "pick", "walk", "pick_carry"]


def test_clips_by_kind_or_name():
    assert choose_clips(NAMES, KINDS, kind="walk", clips=None, count=8) == [0, 2]
    assert choose_clips(NAMES, KINDS, kind="walk", clips=None, count=1) == [0]
    assert choose_clips(NAMES, KINDS, kind="pick", clips=None, count=8) == [1]  # not pick_carry
    assert choose_clips(NAMES, KINDS, kind=None, clips=["proc_0_0003_pick_carry"], count=8) == [3]
    with pytest.raises(SystemExit, match="no clips of kind 'run'; the kinds are pick, pick_carry, walk"):
        choose_clips(NAMES, KINDS, kind="run", clips=None, count=8)
    with pytest.raises(SystemExit, match="no clip named 'proc_9'"):
        choose_clips(NAMES, KINDS, kind=None, clips=["proc_9"], count=8)


def test_how_a_clip_ended():
    up = {"success": False, "head_z": 1.5, "head_z_ref": 1.53, "pelvis_xy_m": 0.1, "behind": False}
    assert how_it_ended({**up, "success": True}) == "tracked"
    assert how_it_ended({**up, "head_z": 0.8}) == "fallen"
    assert how_it_ended({**up, "pelvis_xy_m": 0.4, "behind": True}) == "left behind"
    assert how_it_ended({**up, "pelvis_xy_m": 0.4}) == "ahead or aside"
    assert how_it_ended(up) == "drifted"
