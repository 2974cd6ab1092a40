"""Exact kinematics and null-space geometry of the KUKA LWR4+ (pure: numpy and numba only).

(BEING WRITTEN: the constants below are final; the functions follow the contract in the
module's public API list.)
"""

from __future__ import annotations

import math

import numpy as np

# --- Robot constants (LWR4PLUS.md; standard DH, a_i = 0, theta_i = q_i) -------------------------
D_BS = 0.3105  # base -> shoulder [m]
D_SE = 0.40  # shoulder -> elbow [m]
D_EW = 0.39  # elbow -> wrist [m]
D_WF = 0.078  # wrist -> flange [m]
DH_ALPHA = np.array([math.pi / 2, -math.pi / 2, -math.pi / 2, math.pi / 2, math.pi / 2,
                     -math.pi / 2, 0.0])
DH_D = np.array([D_BS, 0.0, D_SE, 0.0, D_EW, 0.0, D_WF])

JOINT_LIMITS = np.deg2rad([170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 170.0])  # |q_i| <= [rad]
VELOCITY_LIMITS = np.deg2rad([110.0, 110.0, 128.0, 128.0, 204.0, 184.0, 184.0])  # [rad/s]
TORQUE_LIMITS = np.array([176.0, 176.0, 100.0, 100.0, 100.0, 38.0, 38.0])  # [N m]

# The surgical instrument: a straight probe along the flange z axis. The hand holds the handle
# (a grip 0.04-0.10 m from the flange); the tip is 0.19 m from the flange.
T_FLANGE_HANDLE = np.array([[1.0, 0.0, 0.0, 0.0],
                            [0.0, 1.0, 0.0, 0.0],
                            [0.0, 0.0, 1.0, 0.07],
                            [0.0, 0.0, 0.0, 1.0]])
T_FLANGE_TOOL = np.array([[1.0, 0.0, 0.0, 0.0],
                          [0.0, 1.0, 0.0, 0.0],
                          [0.0, 0.0, 1.0, 0.19],
                          [0.0, 0.0, 0.0, 1.0]])
