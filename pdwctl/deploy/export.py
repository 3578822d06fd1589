"""From a result file to the controller image: a FAL policy, or a gait alone."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from .. import results
from ..config import DeployConfig, Experiment, JointCalibration
from ..errors import ImageError, ResultFileError
from .image import Controller, Joint, encode


def joint(c: JointCalibration) -> Joint:
    """A joint's calibration in the record's integer units."""
    return Joint(
        lever_b_um=round(c.lever_b * 1e6),
        lever_c_um=round(c.lever_c * 1e6),
        spring_n_per_m=round(c.spring_constant),
        drum_radius_um=round(c.drum_radius * 1e6),
        equilibrium_offset_us=c.equilibrium_offset,
        equilibrium_gain_us_per_rad=c.equilibrium_gain,
        pretension_offset_us=c.pretension_offset,
        pretension_gain_us_per_mm=c.pretension_gain,
        pulse_min_us=c.pulse_min,
        pulse_max_us=c.pulse_max,
    )


def zero_index(values: np.ndarray, what: str) -> int:
    hits = np.flatnonzero(np.asarray(values) == 0.0)
    if not hits.size:
        raise ResultFileError(f"the {what} action set has no zero offset to hold a gait alone")
    return int(hits[0])


def controller_from(path: str | Path, deploy: DeployConfig | None = None) -> Controller:
    """The controller a result file describes; calibration from ``deploy`` or the file's
    own experiment."""
    attrs = results.root_attrs(path)
    if "config_yaml" not in attrs:
        raise ResultFileError(f"{path}: malformed result: no config_yaml attribute")
    exp: Experiment = results.stored_experiment(path, attrs["config_yaml"])
    policy = results.read_policy(path)
    has_fal = policy.fal is not None
    cal = deploy or exp.deploy
    joints = tuple(joint(j) for j in (cal.hip0, cal.hip1, cal.knee0, cal.knee1))
    if has_fal and exp.fal.variant != "paper":
        raise ImageError(
            f"{path}: the policy was trained with fal.variant {exp.fal.variant!r}: its rules "
            "choose one of the joint offsets, where the image (docs/protocol.md, format 1.0) "
            "holds the paper's one base of 81 rules with three outputs; export a "
            "fal.variant 'paper' policy, or the gait file for open loop"
        )
    if has_fal and (exp.fal.rule_bases != "shared" or exp.fal.decisions != "every_event"):
        raise ImageError(
            f"{path}: the policy was trained with fal.rule_bases {exp.fal.rule_bases!r} and "
            f"fal.decisions {exp.fal.decisions!r}; the image (docs/protocol.md, format 1.0) "
            "holds the paper's one base of 81 rules acting at every event"
        )
    if policy.fal is not None:
        values = policy.fal["values"]
        rules = np.stack([np.argmax(w, axis=1) for w in policy.fal["w"]], axis=1)
        centres = policy.fal["centres"]
    else:
        cfg = exp.fal
        values = cfg.output_values()
        zeros = [
            zero_index(v, n) for v, n in zip(values, ("phi_hip", "k_hip", "phi_knee"), strict=True)
        ]
        rules = np.tile(zeros, (81, 1))
        centres = np.array(cfg.centres)
    return Controller(
        gait_state=policy.target.state,
        gait_actions=policy.target.actions,
        centres=np.asarray(centres),
        phi_hip=values[0],
        k_hip=values[1],
        phi_knee=values[2],
        rules=rules,
        joints=joints,
    )


def export_image(
    path: str | Path, deploy: DeployConfig | None = None, created: int | None = None
) -> tuple[bytes, Controller]:
    ctrl = controller_from(path, deploy)
    return encode(ctrl, int(time.time()) if created is None else created), ctrl
