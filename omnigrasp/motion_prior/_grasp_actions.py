"""The latent action space of a grasp policy: which frozen decoder a run or a checkpoint acts through (torch only;
reading a grasp checkpoint imports :mod:`omnigrasp.rl`)."""

from __future__ import annotations

from pathlib import Path

from ._decoder import LatentActionDecoder, latent_action_decoder


def action_decoder_for(action: str, prior: str | None, device) -> LatentActionDecoder | None:
    """The frozen latent-action decoder of a grasp policy that acts in ``action`` space ("latent": the prior file
    ``prior``, None the shipped one; "joint": no decoder, None)."""
    if action == "joint":
        return None
    if action != "latent":
        raise ValueError(f"action must be 'joint' or 'latent', got {action!r}")
    return latent_action_decoder(prior, device=device)


def checkpoint_action_decoder(checkpoint: str | Path, device) -> LatentActionDecoder | None:
    """The action decoder a grasp checkpoint was trained with (None for joint actions); raises if the prior file
    it names is no longer the one it was trained with."""
    from ..rl import check_prior_of_checkpoint, checkpoint_cfg  # on use: the decoder side loads without the simulator

    cfg = checkpoint_cfg(checkpoint)
    decoder = action_decoder_for(cfg.get("action", "joint"), cfg.get("prior"), device)
    check_prior_of_checkpoint(checkpoint, decoder, cfg)
    return decoder
