"""Periodic images fixed per pair at each neighbour build (as LAMMPS' ghost atoms are).

Positions are wrapped into the box only when the list is rebuilt; between builds a grain may
leave the box (by up to half the skin in y and z; in x also by the mean shear flow's
displacement, :mod:`granmix.engine.skin`), and each pair ``k`` keeps the image of ``j`` that was
nearest at the build, coded in one byte ``image[k]``: ``(ix, iy, iz)`` with ix in -2..2 (a
Lees-Edwards shift of up to Lx/2 plus one period) and iy, iz in -1..1. The separation is then
``x_j - x_i + shift[code]`` with the per-step table

    shift = (-(ix Lx + iy off), -iy Ly, -iz Lz),  dv_x = +iy U,

``off`` the Lees-Edwards image offset continued from its value at the build (unwrapped, so a
wrap of the box's offset into [-Lx/2, Lx/2) does not jump the pairs across y), ``U = gammadot
Ly`` the velocity jump added to ``v_i - v_j``. Affine changes of Ly (box servo) enter through
``Ly``. This replaces three minimum-image roundings per pair and step by one table lookup.

The top bit of the code, ``TOUCHED``, marks a pair that may carry a tangential spring.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from granmix.engine.boundary import (
    BP_L,
    BP_OFFSET_AT_BUILD,
    BP_SHEAR_VELOCITY,
    BP_STRAIN_AT_BUILD,
    BP_STRAIN_OFFSET,
)

TOUCHED = np.uint8(128)
IMAGE_MASK = np.uint8(127)
N_IMAGES = 45  # 5 x 3 x 3
SHIFT_COLUMNS = 4  # x, y, z shift [m], x velocity jump [m/s]
CENTRAL = 22  # code of (0, 0, 0)


@njit(cache=True, inline="always")
def image_code(ix, iy, iz):
    """One-byte code of the image (ix, iy, iz); ix in -2..2, iy and iz in -1..1."""
    return np.uint8(((ix + 2) * 3 + (iy + 1)) * 3 + (iz + 1))


@njit(cache=True)
def update_image_shifts(box, shift):
    """Fill the (N_IMAGES, SHIFT_COLUMNS) table for the current box (see the module doc)."""
    lx, ly, lz = box[BP_L], box[BP_L + 1], box[BP_L + 2]
    off = box[BP_OFFSET_AT_BUILD] + (box[BP_STRAIN_OFFSET] - box[BP_STRAIN_AT_BUILD])
    u = box[BP_SHEAR_VELOCITY]
    for ix in range(-2, 3):
        for iy in range(-1, 2):
            for iz in range(-1, 2):
                c = image_code(ix, iy, iz)
                shift[c, 0] = -(ix * lx + iy * off)
                shift[c, 1] = -iy * ly
                shift[c, 2] = -iz * lz
                shift[c, 3] = iy * u


def new_shift_table() -> np.ndarray:
    return np.zeros((N_IMAGES, SHIFT_COLUMNS))


def image_components(code: int) -> tuple[int, int, int]:
    """(ix, iy, iz) of a code (tests and diagnostics)."""
    c = int(code) & int(IMAGE_MASK)
    return c // 9 - 2, (c // 3) % 3 - 1, c % 3 - 1


__all__ = ["CENTRAL", "IMAGE_MASK", "N_IMAGES", "TOUCHED", "image_code", "image_components",
           "new_shift_table", "update_image_shifts"]
