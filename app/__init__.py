"""nso-sim: hands-on guidance of a simulated KUKA LWR4+ with null-space optimisation.

Conventions, written once for the whole package:

* Angles are in radians everywhere inside; degrees only where a person reads them.
* Quaternions are (w, x, y, z), as in viser and MuJoCo.
* Transforms are 4x4 homogeneous matrices named ``T_parent_child``: ``T_base_flange`` maps
  flange coordinates to base coordinates. The robot's base frame is the world frame, +Z up.
* Lengths in metres, forces in N, torques in N m, time in s.
"""

__version__ = "0.1.0"
