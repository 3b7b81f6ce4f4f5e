"""Reference (non-learning) policies for GeoSK-v0, with the stable-baselines3 ``predict`` interface."""
from __future__ import annotations

from .base import Policy
from .lqr import LQRConfig, LQRPolicy
from .nav import NavConfig, NavFilteredPolicy
from .tpm import TargetPointPolicy, TPMConfig

__all__ = ["Policy", "LQRConfig", "LQRPolicy", "NavConfig", "NavFilteredPolicy", "TPMConfig", "TargetPointPolicy"]
