"""Warp settings shared by the command line, the benchmarks and the tests."""


def quiet_warp() -> None:
    """Silence Warp's start-up banner and its per-module load messages (they would mix into JSON output)."""
    import warp as wp

    wp.config.quiet = True
    wp.config.log_level = wp.LOG_WARNING
