"""Motion data for the motion prior: AMASS-format SMPL-X reading, a procedural dexterous motion set, and a
batched motion library on the device.

* :func:`read_amass_npz` / :func:`read_amass_folder` map AMASS-format SMPL-X files onto the humanoid's
  hinges (Euler x-y-z per joint, clamped to the limits and reported), resampled to 30 Hz.
* :func:`generate_procedural_motions` writes about an hour of standing, reaching, bending, squatting,
  stepping, walking and carrying motion with grasp-synergy hands, by seeded code on the CPU.
* :class:`MotionLib` holds clips as flat tensors and samples reference frames for thousands of worlds.
* :func:`check_motion_lib` measures a library against physical plausibility criteria, :func:`grasp_coverage`
  against what the grasp task needs of the prior (reaches to the table, closed hands, holding while moving).
* :class:`ReachSolver` puts the standing humanoid's wrists at given 6-D poses (trunk and arms by inverse kinematics).
"""

from ._amass import (
    SMPLX_JOINT_NAMES,
    AmassFolderResult,
    AmassFormatError,
    AmassReadCfg,
    humanoid_to_smplx,
    read_amass_folder,
    read_amass_npz,
    smplx_to_humanoid,
    write_amass_npz,
)
from ._checks import PlausibilityReport, check_motion_lib
from ._clip import MotionClip, RetargetReport, resample_clip
from ._coverage import GraspCoverageCfg, coverage_lines, fit_synergy, grasp_coverage
from ._geometry import BodyGeometry, segment_distance
from ._ik import MatrixKinematics
from ._motion_lib import MotionFrame, MotionLib
from ._posing import smooth_root_path
from ._procedural import MOTION_KINDS, ProceduralMotionCfg, generate_procedural_motions, generator_fingerprint
from ._reach import ReachSolver, relaxed_standing_pose
from ._synergies import (
    FINGER_TEMPLATES,
    GRASP_SYNERGIES,
    THUMB_TEMPLATES,
    hand_dof_indices,
    mirror_angles,
    synergy_templates,
)

__all__ = [
    "FINGER_TEMPLATES",
    "GRASP_SYNERGIES",
    "MOTION_KINDS",
    "SMPLX_JOINT_NAMES",
    "THUMB_TEMPLATES",
    "AmassFolderResult",
    "AmassFormatError",
    "AmassReadCfg",
    "BodyGeometry",
    "GraspCoverageCfg",
    "MatrixKinematics",
    "MotionClip",
    "MotionFrame",
    "MotionLib",
    "PlausibilityReport",
    "ProceduralMotionCfg",
    "ReachSolver",
    "RetargetReport",
    "check_motion_lib",
    "coverage_lines",
    "fit_synergy",
    "generate_procedural_motions",
    "generator_fingerprint",
    "grasp_coverage",
    "hand_dof_indices",
    "humanoid_to_smplx",
    "mirror_angles",
    "read_amass_folder",
    "read_amass_npz",
    "relaxed_standing_pose",
    "resample_clip",
    "segment_distance",
    "smooth_root_path",
    "smplx_to_humanoid",
    "synergy_templates",
    "write_amass_npz",
]
