"""The ring of 16 sonars (Fig. 17) and the index of the one closest to a wall.

Transducers sit at the ARIA poses (``sim.world.pioneer.SONAR_POSES``). A real sonar hears the
nearest echo inside its beam, so each reading is the minimum over ``rays_per_cone`` rays spread
evenly across the 30 degree cone (edges included), then noise, then clipped to the 0.1-5 m range
(MobileSim/Stage): an echo-less transducer reads 5 m. The noise is uniform +-``noise_m``;
MobileSim's reference gives no figure for it, so the default, 1 cm, is our choice of "small".
``closest`` is the index of the smallest reading, the lowest index on a tie.
"""

from __future__ import annotations

import math

import numpy as np

from sim.world import pioneer

__all__ = ["SonarRing", "SONAR_NOISE_M", "SONAR_RAYS_PER_CONE"]

SONAR_NOISE_M = 0.01
SONAR_RAYS_PER_CONE = 5


class SonarRing:
    """Sixteen sonars with a cone of ``rays_per_cone`` rays each.

    Parameters (keyword-only)
    -------------------------
    rays_per_cone : rays per cone, an odd integer >= 1 (1 = MobileSim's single ray); default 5.
    noise_m : half-width of the uniform range noise, default 0.01."""

    def __init__(self, *, rays_per_cone: int = SONAR_RAYS_PER_CONE, noise_m: float = SONAR_NOISE_M):
        rays = rays_per_cone
        if isinstance(rays, bool) or not isinstance(rays, int) or rays < 1 or rays % 2 == 0:
            raise ValueError(f"rays_per_cone must be an odd integer >= 1, not {rays!r}")
        if isinstance(noise_m, bool) or not isinstance(noise_m, (int, float)) \
                or not math.isfinite(noise_m) or noise_m < 0:
            raise ValueError(f"noise_m must be a non-negative finite number, not {noise_m!r}")
        self.rays_per_cone = rays
        self.noise_m = float(noise_m)
        half = pioneer.SONAR_CONE_DEG / 2 if rays > 1 else 0.0
        spread = np.radians(np.linspace(-half, half, rays))
        poses = pioneer.SONAR_POSES
        self._mount = np.repeat(poses[:, :2], rays, axis=0)            # (16 * rays_per_cone, 2)
        self._bearings = (np.radians(poses[:, 2])[:, None] + spread[None, :]).ravel()

    def rays(self, pose: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
        """World-frame origins and unit directions of all cone rays, transducer by transducer:
        both (16 * rays_per_cone, 2)."""
        x, y, th = pose
        c, s = math.cos(th), math.sin(th)
        mx, my = self._mount[:, 0], self._mount[:, 1]
        origins = np.column_stack([x + c * mx - s * my, y + s * mx + c * my])
        angles = th + self._bearings
        return origins, np.column_stack([np.cos(angles), np.sin(angles)])

    def ranges(self, hits: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """The 16 readings from the ray-cast distances ``hits`` of ``rays()``: the minimum over each
        cone, noise added, kept in [0.1, 5] m."""
        ranges = hits.reshape(pioneer.SONAR_POSES.shape[0], self.rays_per_cone).min(axis=1)
        if self.noise_m:
            ranges = ranges + rng.uniform(-self.noise_m, self.noise_m, ranges.size)
        return np.clip(ranges, pioneer.SONAR_MIN_RANGE_M, pioneer.SONAR_MAX_RANGE_M)

    @staticmethod
    def closest(ranges: np.ndarray) -> int:
        """Index (0-15) of the smallest reading."""
        return int(np.argmin(ranges))
