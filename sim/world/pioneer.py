"""The Pioneer 3-DX numbers the simulator uses, in one place, each with its source.

Frame: +x forward, +y left, angles counter-clockwise, origin at the centre of rotation (the axle
midpoint). Lengths in metres, angles in degrees unless a name says otherwise. The sources are the
public robot description files collected in shared/reference/pioneer3dx.md: ARIA's
``params/p3dx.p`` (ARIA), MobileSim/Stage world files (MobileSim), and the P3-DX data sheet.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "BODY_FRONT_M", "BODY_REAR_M", "BODY_WIDTH_M", "MASS_KG",
    "SONAR_POSES", "SONAR_MIN_RANGE_M", "SONAR_MAX_RANGE_M", "SONAR_CONE_DEG",
    "LASER_X_M", "LASER_FIRST_DEG", "LASER_LAST_DEG", "LASER_BEAMS", "LASER_RANGE_M",
    "LASER_RANGE_NOISE_M", "LASER_ANGLE_NOISE_RAD",
]

# Body: a rectangle around the footprint. ARIA: 511 mm long, 210 mm ahead of and 301 mm behind the
# axle, 425 mm wide (with the wheels; MobileSim's 0.400 m leaves them out, so ARIA's is the safer
# outline for collisions and clearance).
BODY_FRONT_M = 0.210
BODY_REAR_M = 0.301
BODY_WIDTH_M = 0.425
# Mass: 9 kg, the P3-DX data sheet (not in pioneer3dx.md). It only sets how contacts push back.
MASS_KG = 9.0

# Sonar ring, ARIA SonarUnit lines: (x_m, y_m, heading_deg) for transducers 0-15 (Fig. 17).
SONAR_POSES = np.array([
    (0.069, 0.136, 90.0), (0.114, 0.119, 50.0), (0.148, 0.078, 30.0), (0.166, 0.027, 10.0),
    (0.166, -0.027, -10.0), (0.148, -0.078, -30.0), (0.114, -0.119, -50.0), (0.069, -0.136, -90.0),
    (-0.157, -0.136, -90.0), (-0.203, -0.119, -130.0), (-0.237, -0.078, -150.0),
    (-0.255, -0.027, -170.0), (-0.255, 0.027, 170.0), (-0.237, 0.078, 150.0),
    (-0.203, 0.119, 130.0), (-0.157, 0.136, 90.0),
])
SONAR_POSES.setflags(write=False)
SONAR_MIN_RANGE_M = 0.1   # MobileSim/Stage
SONAR_MAX_RANGE_M = 5.0   # MobileSim/Stage (ARIA caps at 4.335 m)
SONAR_CONE_DEG = 30.0     # MobileSim/Stage

# Laser, SICK LMS200: mounted 18 mm ahead of the rotation centre (ARIA); 0-180 degrees from the
# robot's right to its left every half degree (the paper, Sec. IV: 361 beams); 9 m range (paper).
LASER_X_M = 0.018
LASER_FIRST_DEG = -90.0
LASER_LAST_DEG = 90.0
LASER_BEAMS = 361
LASER_RANGE_M = 9.0
# MobileSim's laser noise: uniform +-5 mm in range, +-0.0007 rad in bearing.
LASER_RANGE_NOISE_M = 0.005
LASER_ANGLE_NOISE_RAD = 0.0007
