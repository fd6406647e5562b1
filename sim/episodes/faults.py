"""Faults (the paper's Table II) as hooks composed onto :class:`sim.episodes.env.PathFollowingEnv`.

Each fault is a small object with some of the hook methods below; the env calls every
installed fault's hooks (all default to "no change"), so faults compose freely:

=====================  =========================================================  ========
fault                  what it does                                               hook
=====================  =========================================================  ========
``ControlLatency``     a decision's parameters reach the CPG ``latency_s`` after  latency_s
                       its observation (rounded to physics steps)
``EncoderDrift``       every joint target offset by sign_j * rate * t, signs      joint_offsets
                       seeded per episode (``SeedSequence([seed, 4])``), updated
                       at the record rate (20 Hz)
``WeakActuators``      every motor's force limit times ``torque_scale``           torque_scale
``PerceptionNoise``    Gaussian noise (std m, ``SeedSequence([seed, 2])``) on     perceive
                       the perceived E, clipped at 0
``DepthNoise``         Gaussian noise (std m) on every pixel of the depth         depth_noise_m
                       camera's image (the camera seeds it per episode), as on
                       the physical robot; no effect with the ground truth
=====================  =========================================================  ========

Use them as Gymnasium wrappers (``ControlLatencyWrapper(env, 0.3)``) or install the hooks
directly (``env.unwrapped.add_fault(ControlLatency(0.3))``). A wrapper on anything that
is not a PathFollowingEnv raises ValueError. :class:`FaultConfig` is the plain-data
form (``configs/faults.toml``'s condition keys, the fields of ``EpisodeConfig.faults``);
:meth:`FaultConfig.faults` gives the hooks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import gymnasium
import numpy as np

from sim.episodes.scene import derived_seed

__all__ = [
    "FAULT_KEYS",
    "ControlLatency",
    "ControlLatencyWrapper",
    "DepthNoise",
    "DepthNoiseWrapper",
    "EncoderDrift",
    "EncoderDriftWrapper",
    "Fault",
    "FaultConfig",
    "PerceptionNoise",
    "PerceptionNoiseWrapper",
    "WeakActuators",
    "WeakActuatorsWrapper",
]


def _non_negative(name: str, value: float) -> float:
    value = float(value)
    if not (math.isfinite(value) and value >= 0):
        raise ValueError(f"{name}: expected a finite number >= 0, got {value!r}")
    return value


class Fault:
    """The hook interface (every hook a no-op); subclasses override what they change."""

    latency_s = 0.0
    torque_scale = 1.0
    depth_noise_m = 0.0  # std of the depth camera's per-pixel noise (m), read at reset

    def reset(self, seed: int) -> None:
        """Called at every env reset with the episode's seed."""

    def perceive(self, e: float) -> float:
        """The E the controller sees, from the perception's E (m)."""
        return e

    def joint_offsets(self, t: float) -> np.ndarray | None:
        """(18,) offsets (rad) on the joint targets at time t (s), or None."""
        return None


class ControlLatency(Fault):
    def __init__(self, latency_s: float) -> None:
        self.latency_s = _non_negative("control_latency_s", latency_s)


class EncoderDrift(Fault):
    def __init__(self, rate_rad_s: float) -> None:
        self.rate_rad_s = _non_negative("encoder_drift_rad_s", rate_rad_s)
        self.signs = np.ones(18)

    def reset(self, seed: int) -> None:
        rng = np.random.default_rng(derived_seed(seed, 4))
        self.signs = rng.choice([-1.0, 1.0], size=18)

    def joint_offsets(self, t: float) -> np.ndarray | None:
        return self.signs * (self.rate_rad_s * t) if self.rate_rad_s > 0 else None


class WeakActuators(Fault):
    def __init__(self, torque_scale: float) -> None:
        scale = float(torque_scale)
        if not (math.isfinite(scale) and scale > 0):
            raise ValueError(f"torque_scale: expected a finite number > 0, got {torque_scale!r}")
        self.torque_scale = scale


class DepthNoise(Fault):
    def __init__(self, std_m: float) -> None:
        self.depth_noise_m = _non_negative("depth_noise_m", std_m)


class PerceptionNoise(Fault):
    def __init__(self, std_m: float) -> None:
        self.std_m = _non_negative("perception_noise_m", std_m)
        self._rng = np.random.default_rng(0)

    def reset(self, seed: int) -> None:
        self._rng = np.random.default_rng(derived_seed(seed, 2))

    def perceive(self, e: float) -> float:
        if self.std_m == 0:
            return e
        return max(0.0, e + float(self._rng.normal(0.0, self.std_m)))


@dataclass(frozen=True)
class FaultConfig:
    """Fault magnitudes (0 / 1 = off), the keys of ``[[evaluate.conditions]]``.

    =====================  ======  ================================================
    field                  unit    meaning
    =====================  ======  ================================================
    perception_noise_m     m       std of the noise on E
    depth_noise_m          m       std of the depth camera's per-pixel noise
    encoder_drift_rad_s    rad/s   joint offsets growing at this rate
    torque_scale           --      factor on every torque limit (weakened actuators)
    control_latency_s      s       delay from observation to new parameters
    =====================  ======  ================================================
    """

    perception_noise_m: float = 0.0
    depth_noise_m: float = 0.0
    encoder_drift_rad_s: float = 0.0
    torque_scale: float = 1.0
    control_latency_s: float = 0.0

    def __post_init__(self) -> None:
        self.faults()  # validates every field, naming it

    def faults(self) -> list[Fault]:
        """The hooks of the faults that are on."""
        out: list[Fault] = []
        if _non_negative("perception_noise_m", self.perception_noise_m) > 0:
            out.append(PerceptionNoise(self.perception_noise_m))
        if _non_negative("depth_noise_m", self.depth_noise_m) > 0:
            out.append(DepthNoise(self.depth_noise_m))
        if _non_negative("encoder_drift_rad_s", self.encoder_drift_rad_s) > 0:
            out.append(EncoderDrift(self.encoder_drift_rad_s))
        if WeakActuators(self.torque_scale).torque_scale != 1.0:
            out.append(WeakActuators(self.torque_scale))
        if _non_negative("control_latency_s", self.control_latency_s) > 0:
            out.append(ControlLatency(self.control_latency_s))
        return out


#: the condition keys of configs/faults.toml, with their meaning
FAULT_KEYS = {
    "perception_noise_m": "std of the noise on E (m)",
    "depth_noise_m": "std of the depth camera's per-pixel noise (m)",
    "encoder_drift_rad_s": "joint offsets growing at this rate (rad/s)",
    "torque_scale": "factor on every torque limit (weakened actuators)",
    "control_latency_s": "delay from observation to new parameters (s)",
}
assert set(FAULT_KEYS) == {f.name for f in fields(FaultConfig)}


class _FaultWrapper(gymnasium.Wrapper):
    """Installs one fault's hooks into the PathFollowingEnv it wraps."""

    def __init__(self, env, fault: Fault) -> None:
        from sim.episodes.env import PathFollowingEnv

        if not isinstance(getattr(env, "unwrapped", None), PathFollowingEnv):
            raise ValueError(
                f"env: {type(self).__name__} wraps a sim.episodes.env.PathFollowingEnv, "
                f"got {type(env).__name__}"
            )
        super().__init__(env)
        self.fault = fault
        env.unwrapped.add_fault(fault)


class ControlLatencyWrapper(_FaultWrapper):
    def __init__(self, env, latency_s: float) -> None:
        super().__init__(env, ControlLatency(latency_s))


class EncoderDriftWrapper(_FaultWrapper):
    def __init__(self, env, rate_rad_s: float) -> None:
        super().__init__(env, EncoderDrift(rate_rad_s))


class WeakActuatorsWrapper(_FaultWrapper):
    def __init__(self, env, torque_scale: float) -> None:
        super().__init__(env, WeakActuators(torque_scale))


class DepthNoiseWrapper(_FaultWrapper):
    def __init__(self, env, std_m: float) -> None:
        super().__init__(env, DepthNoise(std_m))


class PerceptionNoiseWrapper(_FaultWrapper):
    def __init__(self, env, std_m: float) -> None:
        super().__init__(env, PerceptionNoise(std_m))
