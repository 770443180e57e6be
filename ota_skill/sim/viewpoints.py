"""The active camera's viewpoint space: a grid on a hemisphere around the workspace centre.

A viewpoint is (theta, phi) in radians: theta is the polar angle from the world +z axis
(10 deg = nearly overhead), phi the azimuth from the world +x axis (phi = 0 is the far end of
the table, where RLBench's front camera stands; the robot sits at phi = 180 deg, outside the
grid). The camera sits at ``centre + radius * (sin t cos p, sin t sin p, cos t)`` and always
looks at ``centre``. Paper (Sec. V): r = 1.2 m, theta 10..60 deg, phi -135..135 deg, 5 deg
steps; the authors' released config uses r = 1.3 m, theta 20..60 deg, 10 deg steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

WORKSPACE_CENTRE = (0.0, 0.0, 0.0)
"""Where every viewpoint looks (m, world frame): the table-top centre, in front of the robot."""


@dataclass(frozen=True)
class ViewpointGrid:
    """A theta x phi grid of camera positions on a sphere of fixed radius around a centre."""

    radius: float = 1.2
    """Distance from the workspace centre to the camera (m)."""
    theta_deg: tuple[float, float] = (10.0, 60.0)
    """Polar-angle range from +z, inclusive (deg)."""
    phi_deg: tuple[float, float] = (-135.0, 135.0)
    """Azimuth range from +x, inclusive (deg)."""
    step_deg: float = 5.0
    """Grid spacing on both axes (deg)."""
    centre: tuple[float, float, float] = WORKSPACE_CENTRE
    """The point every viewpoint looks at (m, world frame)."""

    def __post_init__(self):
        for name, (lo, hi) in (("theta_deg", self.theta_deg), ("phi_deg", self.phi_deg)):
            if not lo <= hi:
                raise ValueError(f"{name} must be (low, high) with low <= high, got {(lo, hi)}")
        if not 0.0 <= self.theta_deg[0] and self.theta_deg[1] < 90.0:
            raise ValueError(f"theta_deg must lie in [0, 90), got {self.theta_deg}")
        if self.radius <= 0 or self.step_deg <= 0:
            raise ValueError("radius and step_deg must be positive")

    # -- the grid ---------------------------------------------------------------------------
    @property
    def num_theta(self) -> int:
        """Number of theta bins (11 for the paper's grid)."""
        return round((self.theta_deg[1] - self.theta_deg[0]) / self.step_deg) + 1

    @property
    def num_phi(self) -> int:
        """Number of phi bins (55 for the paper's grid)."""
        return round((self.phi_deg[1] - self.phi_deg[0]) / self.step_deg) + 1

    @property
    def bounds(self) -> torch.Tensor:
        """(2, 2) tensor [[theta_lo, phi_lo], [theta_hi, phi_hi]] in radians."""
        return torch.deg2rad(torch.tensor([[self.theta_deg[0], self.phi_deg[0]],
                                           [self.theta_deg[1], self.phi_deg[1]]]))

    def angles(self, theta_idx: torch.Tensor, phi_idx: torch.Tensor) -> torch.Tensor:
        """Grid indices (N,), (N,) -> (N, 2) angles (theta, phi) in radians."""
        theta = self.theta_deg[0] + self.step_deg * theta_idx.to(torch.float32)
        phi = self.phi_deg[0] + self.step_deg * phi_idx.to(torch.float32)
        return torch.deg2rad(torch.stack([theta, phi], dim=-1))

    def indices(self, angles: torch.Tensor) -> torch.Tensor:
        """(N, 2) angles in radians -> (N, 2) nearest grid indices (theta_idx, phi_idx), clamped."""
        deg = torch.rad2deg(angles)
        t = torch.round((deg[..., 0] - self.theta_deg[0]) / self.step_deg).clamp(0, self.num_theta - 1)
        p = torch.round((deg[..., 1] - self.phi_deg[0]) / self.step_deg).clamp(0, self.num_phi - 1)
        return torch.stack([t, p], dim=-1).long()

    def snap(self, angles: torch.Tensor) -> torch.Tensor:
        """Nearest grid viewpoint for each of (N, 2) angles (clipped to the range)."""
        idx = self.indices(angles)
        return self.angles(idx[..., 0], idx[..., 1])

    def clip(self, angles: torch.Tensor) -> torch.Tensor:
        """Clip (N, 2) angles into the grid's range (no snapping)."""
        b = self.bounds.to(angles)
        return torch.maximum(torch.minimum(angles, b[1]), b[0])

    def validate(self, angles: torch.Tensor) -> None:
        """Raise ValueError unless (N, 2) angles are finite and inside the range (1e-6 slack)."""
        if angles.ndim != 2 or angles.shape[-1] != 2:
            raise ValueError(f"a viewpoint is (N, 2) (theta, phi) in radians, got shape {tuple(angles.shape)}")
        if not torch.isfinite(angles).all():
            raise ValueError(f"viewpoint contains NaN or inf: {angles.tolist()}")
        b = self.bounds.to(angles)
        bad = ((angles < b[0] - 1e-6) | (angles > b[1] + 1e-6)).any(dim=-1)
        if bad.any():
            lo, hi = torch.rad2deg(b).tolist()
            raise ValueError(
                f"viewpoint out of range: {torch.rad2deg(angles[bad]).tolist()} deg; "
                f"theta must lie in [{lo[0]}, {hi[0]}] and phi in [{lo[1]}, {hi[1]}] deg")

    # -- geometry ---------------------------------------------------------------------------
    def position(self, angles: torch.Tensor) -> torch.Tensor:
        """(N, 2) angles -> (N, 3) camera positions in the world frame."""
        theta, phi = angles[..., 0], angles[..., 1]
        offset = torch.stack([torch.sin(theta) * torch.cos(phi), torch.sin(theta) * torch.sin(phi),
                              torch.cos(theta)], dim=-1)
        return torch.tensor(self.centre, dtype=angles.dtype, device=angles.device) + self.radius * offset

    def spherical(self, position: torch.Tensor) -> torch.Tensor:
        """(N, 3) world positions -> (N, 2) (theta, phi) about the centre (radius ignored)."""
        d = position - torch.tensor(self.centre, dtype=position.dtype, device=position.device)
        theta = torch.atan2(torch.linalg.norm(d[..., :2], dim=-1), d[..., 2])
        return torch.stack([theta, torch.atan2(d[..., 1], d[..., 0])], dim=-1)

    def initial(self, n: int = 1) -> torch.Tensor:
        """Reset viewpoint as the authors' code: theta mid-range, phi = 0; (n, 2) radians."""
        theta = math.radians(self.snap_deg(sum(self.theta_deg) / 2, self.theta_deg))
        phi = math.radians(self.snap_deg(0.0, self.phi_deg))
        return torch.tensor([[theta, phi]]).repeat(n, 1)

    def snap_deg(self, value: float, rng: tuple[float, float]) -> float:
        """Nearest grid value (deg) to ``value`` inside ``rng``."""
        k = round((min(max(value, rng[0]), rng[1]) - rng[0]) / self.step_deg)
        return rng[0] + k * self.step_deg


PAPER_GRID = ViewpointGrid()
"""The paper's grid: r = 1.2 m, theta 10..60 deg, phi -135..135 deg, 5 deg (11 x 55 viewpoints)."""

RELEASED_GRID = ViewpointGrid(radius=1.3, theta_deg=(20.0, 60.0), step_deg=10.0)
"""The authors' released config: r = 1.3 m, theta 20..60 deg, phi -135..135 deg, 10 deg (5 x 28)."""

GRIDS = {"paper": PAPER_GRID, "released": RELEASED_GRID}
"""Grids by name, for configs."""
