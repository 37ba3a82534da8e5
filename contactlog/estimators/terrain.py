"""Terrain models for the kinematics term (method.md 2.3): flat, footholds, heightmap."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from contactlog.errors import ConfigError, DataError
from contactlog.estimators.params import TerrainParams

__all__ = ["FlatTerrain", "HeightMap", "Terrain", "load_heightmap", "make_terrain"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class FlatTerrain:
    """A plane `z = height` with spread `sigma` (the paper's flat terrain; Table II: 0.2 m)."""

    height: float
    sigma: float

    def query(self, xy: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Ground height and its spread under the points `xy (..., 2)`."""
        shape = xy.shape[:-1]
        return np.full(shape, self.height), np.full(shape, self.sigma)


@dataclass(frozen=True)
class HeightMap:
    """A regular grid of heights (and spreads): cell (i, j) is at x0 + j r, y0 + i r."""

    x0: float
    y0: float
    resolution: float
    height: FloatArray
    """(ny, nx) m."""
    sigma: FloatArray
    """(ny, nx) m."""
    outside_height: float
    outside_sigma: float

    def query(self, xy: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Bilinear height and spread under `xy (..., 2)`; outside the grid the fallback plane."""
        ny, nx = self.height.shape
        gx = (xy[..., 0] - self.x0) / self.resolution
        gy = (xy[..., 1] - self.y0) / self.resolution
        inside = (gx >= 0) & (gx <= nx - 1) & (gy >= 0) & (gy <= ny - 1)
        gxc = np.clip(gx, 0, nx - 1)
        gyc = np.clip(gy, 0, ny - 1)
        j0 = np.minimum(np.floor(gxc).astype(np.intp), max(nx - 2, 0))
        i0 = np.minimum(np.floor(gyc).astype(np.intp), max(ny - 2, 0))
        j1 = np.minimum(j0 + 1, nx - 1)
        i1 = np.minimum(i0 + 1, ny - 1)
        fx = gxc - j0
        fy = gyc - i0

        def interp(grid: FloatArray) -> FloatArray:
            top = grid[i0, j0] * (1 - fx) + grid[i0, j1] * fx
            bottom = grid[i1, j0] * (1 - fx) + grid[i1, j1] * fx
            return np.asarray(top * (1 - fy) + bottom * fy, dtype=np.float64)

        h = np.where(inside, interp(self.height), self.outside_height)
        s = np.where(inside, interp(self.sigma), self.outside_sigma)
        return np.asarray(h, dtype=np.float64), np.asarray(s, dtype=np.float64)


Terrain = FlatTerrain | HeightMap


def load_heightmap(path: Path, outside_height: float, outside_sigma: float) -> HeightMap:
    """Read a `.npz` height map: arrays x0, y0, resolution, height (ny, nx), optional sigma."""
    try:
        with np.load(path, allow_pickle=False) as data:
            fields = {k: np.asarray(data[k], dtype=np.float64) for k in data.files}
    except (OSError, ValueError) as err:
        msg = f"{path}: cannot read the height map ({err}); give a .npz written by numpy.savez"
        raise DataError(msg) from err
    missing = [k for k in ("x0", "y0", "resolution", "height") if k not in fields]
    if missing:
        msg = f"{path}: height map lacks {', '.join(missing)}; it needs x0, y0, resolution, height"
        raise DataError(msg)
    height = fields["height"]
    if height.ndim != 2 or min(height.shape) < 2 or float(fields["resolution"]) <= 0:
        msg = f"{path}: height must be a 2-D grid of at least 2 x 2 cells, resolution > 0"
        raise DataError(msg)
    sigma = fields.get("sigma", np.full(height.shape, outside_sigma))
    if sigma.shape != height.shape or np.any(sigma <= 0):
        msg = f"{path}: sigma must have the shape of height and be positive"
        raise DataError(msg)
    return HeightMap(
        x0=float(fields["x0"]), y0=float(fields["y0"]), resolution=float(fields["resolution"]),
        height=height, sigma=sigma, outside_height=outside_height, outside_sigma=outside_sigma,
    )


def make_terrain(params: TerrainParams, sigma: float, outside_sigma: float) -> Terrain:
    """The static terrain of `params` (`footholds` starts from the flat plane), with the
    resolved spreads `sigma` (flat) and `outside_sigma` (heightmap)."""
    if params.model == "heightmap":
        if params.path is None:
            msg = "estimators.prob.terrain.path: the heightmap terrain needs a .npz file path"
            raise ConfigError(msg)
        return load_heightmap(Path(params.path), params.height, outside_sigma)
    return FlatTerrain(params.height, sigma)
