"""glowsim: a physically based, simulated benchmark of camera-parameter optimisation for robot
perception under severe lighting (a simulated reproduction of "Making the Flow Glow", IROS 2024)."""
from __future__ import annotations

__version__ = "0.1.0"
