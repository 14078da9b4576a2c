"""``omnigrasp export-usd``: a recorded episode (``.npz``) to USD for animation tools, and optionally to video."""

from __future__ import annotations

import time
from pathlib import Path

from ._parser import CliError, add_device_argument, positive_int


def _check(args) -> None:
    from ..export import USD_SUFFIXES, VIDEO_SUFFIXES, Recording, RecordingError
    from ._checks import check_suffix

    args.output = args.output or str(Path(args.recording).with_suffix(".usdc"))
    check_suffix("-o/--output", args.output, USD_SUFFIXES)
    check_suffix("--video", args.video, VIDEO_SUFFIXES)
    try:
        args.loaded = Recording.load(args.recording)
    except (FileNotFoundError, RecordingError) as err:
        raise CliError(str(err)) from None


def _run(args) -> int:
    from ..export import CameraCfg, render_video, write_usd

    rec, out = args.loaded, Path(args.output)
    start = time.perf_counter()
    write_usd(rec, out, skeleton=args.skeleton, rigid_bodies=args.rigid_bodies)
    ms = (time.perf_counter() - start) * 1e3 / rec.frame_count
    forms = " + ".join(f for f, on in (("rigid bodies", args.rigid_bodies), ("UsdSkel skeleton", args.skeleton)) if on)
    print(
        f"wrote {out}: {rec.frame_count} frames at {rec.fps:g} fps ({forms}; {ms:.2f} ms/frame). "
        "Blender reads frame N at time code N and keeps its scene at 24 fps: set the scene's frame rate to match."
    )
    if args.video:
        camera = CameraCfg(follow=not args.fixed_camera)
        video = render_video(
            rec,
            args.video,
            width=args.width,
            height=args.height,
            device=args.device,
            camera=camera,
            frame_step=args.frame_step,
            shadows=not args.no_shadows,
            checker_ground=not args.plain_ground,
        )
        print(f"wrote {video}")
    return 0


def register(sub) -> None:
    p = sub.add_parser(
        "export-usd",
        help="export a recorded episode (.npz) to USD (.usda/.usdc), optionally also to MP4/GIF",
        description=(
            "Write a recorded episode as a USD stage (Z up, metres, time code = frame): the humanoid as "
            "time-sampled Xforms with tessellated meshes and as a UsdSkel skeleton, the object, the table and "
            "the reference trajectory."
        ),
    )
    p.add_argument("recording", metavar="RECORDING.npz", help="episode written by Recording.save / EpisodeRecorder")
    p.add_argument("-o", "--output", metavar="FILE", help="output .usd, .usda or .usdc (default: RECORDING.usdc)")
    p.add_argument(
        "--no-skeleton", dest="skeleton", action="store_false", help="leave out the UsdSkel skeleton and animation"
    )
    p.add_argument(
        "--no-rigid-bodies",
        dest="rigid_bodies",
        action="store_false",
        help="leave out the per-body time-sampled Xforms (keep only the skeleton)",
    )
    p.add_argument("--video", metavar="FILE", help="also render the episode to FILE (.mp4 or .gif)")
    p.add_argument("--width", type=positive_int, default=640, help="video width [px]")
    p.add_argument("--height", type=positive_int, default=480, help="video height [px]")
    add_device_argument(p, "device that renders --video", used_when=lambda args: bool(args.video))
    p.add_argument("--frame-step", type=positive_int, default=1, help="render every N-th frame (1: every frame)")
    p.add_argument(
        "--fixed-camera", action="store_true", help="one camera framing the whole episode instead of following"
    )
    p.add_argument("--no-shadows", action="store_true", help="render without shadows (faster on the CPU)")
    p.add_argument("--plain-ground", action="store_true", help="render the ground without checkers (faster on the CPU)")
    p.set_defaults(func=_run, check=_check)
