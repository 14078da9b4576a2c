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


def test_reference_targets_hold_the_pelvis_near_its_reference():
    """``--reference-targets`` plays PD targets at the reference's hinge angles (no checkpoint needed): on a standing
    clip the PD control alone keeps the pelvis within a centimetre of the reference over the first second."""
    from pathlib import Path

    from benchmarks.imitation_rollout import roll_out
    from omnigrasp.rl.imitation import load_motion_lib

    lib = load_motion_lib("procedural", device="cpu", procedural_clips=8, seed=0)
    stand = choose_clips(lib.names, lib.kinds, kind="stand", clips=None, count=1)
    rows, arrays, dt, _ = roll_out(Path("no-checkpoint.pt"), stand, lib, device="cpu", strip=None,
                                   reference_targets=True, max_seconds=1.2)
    assert rows[0]["clip"] == lib.names[stand[0]] and abs(rows[0]["pelvis_below_ref_1s_mm"]) < 10.0
    assert arrays["pelvis_z"].shape[1] == 1 and dt > 0
