"""Cell list and Verlet half list with skin; contact history carried across rebuilds.

- Cells are at least the largest pair cutoff ``2 R_max + skin`` wide, so any size ratio works
  (the per-pair cutoff ``R_i + R_j + skin`` keeps small-small pairs few).
- The list is a HALF list in CSR form: row ``i`` holds the neighbours ``j > i`` (each pair once);
  pairs of two frozen particles are left out (they exert nothing on anyone that moves).
- Lees-Edwards: a neighbouring cell row across the y boundary is searched around the x position
  shifted by the image offset.
- Particles are sorted by cell at each rebuild (the caller permutes its arrays), and wrapped
  into the box; each pair's periodic image is fixed until the next build, one byte per pair
  (:mod:`granmix.engine.images`).
- The tangential spring ``xi`` of each pair lives in a flat table aligned with the list; a
  rebuild collects the non-zero springs as (i, j, xi) in new particle indices and inserts them
  into the new list (``xi`` changes sign when the pair's order flips, since it is i's
  contact-point displacement relative to j).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from granmix.engine.boundary import BP_L, BP_LO, BP_OFFSET, BP_Y_PERIODIC
from granmix.engine.images import TOUCHED, image_code


def cell_counts(box: np.ndarray, cutoff: float) -> np.ndarray:
    """Number of cells per direction (int64 (3,)), each at least ``cutoff`` [m] wide."""
    n = np.maximum(1, np.floor(box[BP_L:BP_L + 3] / cutoff)).astype(np.int64)
    return n


@njit(cache=True)
def assign_cells(x, box, ncell, cell_of):
    """Linear cell index of each particle (clamped into the grid for a bounded y)."""
    lx, ly, lz = box[BP_L], box[BP_L + 1], box[BP_L + 2]
    for i in range(x.shape[0]):
        cx = int(math.floor((x[i, 0] - box[BP_LO]) / lx * ncell[0]))
        cy = int(math.floor((x[i, 1] - box[BP_LO + 1]) / ly * ncell[1]))
        cz = int(math.floor((x[i, 2] - box[BP_LO + 2]) / lz * ncell[2]))
        cx = min(max(cx, 0), ncell[0] - 1)
        cy = min(max(cy, 0), ncell[1] - 1)
        cz = min(max(cz, 0), ncell[2] - 1)
        cell_of[i] = (cx * ncell[1] + cy) * ncell[2] + cz


@njit(cache=True)
def _cell_x(xv, box, ncell):
    c = int(math.floor((xv - box[BP_LO]) / box[BP_L] * ncell[0]))
    c %= ncell[0]
    return c


@njit(cache=True)
def build_half_list(x, radius, frozen, cell_of, box, ncell, skin, offsets, nbr, image):
    """Fill the CSR half list and each pair's image code; particles must be sorted by
    ``cell_of`` and wrapped into the box (:mod:`granmix.engine.images`).

    Returns the number of pairs found; if it exceeds ``len(nbr)`` the list is incomplete and the
    caller must grow ``nbr`` and call again (overflow detection).
    """
    n = x.shape[0]
    ncells = ncell[0] * ncell[1] * ncell[2]
    start = np.zeros(ncells + 1, dtype=np.int64)
    for i in range(n):
        start[cell_of[i] + 1] += 1
    for c in range(ncells):
        start[c + 1] += start[c]
    lx, ly, lz = box[BP_L], box[BP_L + 1], box[BP_L + 2]
    ilx, ily, ilz = 1.0 / lx, 1.0 / ly, 1.0 / lz  # multiply, not divide, per candidate pair
    y_periodic = box[BP_Y_PERIODIC] != 0.0
    offset = box[BP_OFFSET]
    small = ncell[0] < 3 or ncell[1] < 3 or ncell[2] < 3
    cap = nbr.shape[0]
    k = 0
    for i in range(n):
        offsets[i] = k
        row_start = k
        c = cell_of[i]
        cz = c % ncell[2]
        cy = (c // ncell[2]) % ncell[1]
        cx0 = c // (ncell[2] * ncell[1])
        for dyc in range(-1, 2):
            cy2 = cy + dyc
            shift = 0.0
            if cy2 < 0 or cy2 >= ncell[1]:
                if not y_periodic:
                    continue
                if cy2 < 0:
                    cy2 += ncell[1]
                    shift = offset  # j near the top: its image below sits at x - offset
                else:
                    cy2 -= ncell[1]
                    shift = -offset
            cxc = cx0 if shift == 0.0 else _cell_x(x[i, 0] + shift, box, ncell)
            for dxc in range(-1, 2):
                cx2 = (cxc + dxc) % ncell[0]
                for dzc in range(-1, 2):
                    cz2 = (cz + dzc) % ncell[2]
                    c2 = (cx2 * ncell[1] + cy2) * ncell[2] + cz2
                    # Rows are sorted by cell: a lower cell holds only j < i, a higher one only
                    # j > i, so half the stencil is skipped without looking at its grains.
                    if c2 < c:
                        continue
                    first = i + 1 if c2 == c else start[c2]
                    for j in range(first, start[c2 + 1]):
                        if frozen[i] and frozen[j]:
                            continue
                        dx = x[j, 0] - x[i, 0]
                        dy = x[j, 1] - x[i, 1]
                        dz = x[j, 2] - x[i, 2]
                        iy = 0.0
                        if y_periodic:
                            iy = np.rint(dy * ily)
                            dy -= iy * ly
                            dx -= iy * offset
                        ix = np.rint(dx * ilx)
                        iz = np.rint(dz * ilz)
                        dx -= lx * ix
                        dz -= lz * iz
                        rc = radius[i] + radius[j] + skin
                        if dx * dx + dy * dy + dz * dz >= rc * rc:
                            continue
                        if small:
                            # Few cells: the stencil may visit a cell twice; keep pairs unique.
                            seen = False
                            for m in range(row_start, min(k, cap)):
                                if nbr[m] == j:
                                    seen = True
                                    break
                            if seen:
                                continue
                        if k < cap:
                            nbr[k] = j
                            image[k] = image_code(int(ix), int(iy), int(iz))
                        k += 1
    offsets[n] = k
    return k


@njit(cache=True)
def collect_history(offsets, nbr, xi, new_index):
    """Non-zero springs of a list as (a, b, xi) with a, b mapped through ``new_index``."""
    n = offsets.shape[0] - 1
    count = 0
    for k in range(offsets[n]):
        if xi[k, 0] != 0.0 or xi[k, 1] != 0.0 or xi[k, 2] != 0.0:
            count += 1
    a = np.empty(count, dtype=np.int64)
    b = np.empty(count, dtype=np.int64)
    s = np.empty((count, 3))
    m = 0
    for i in range(n):
        for k in range(offsets[i], offsets[i + 1]):
            if xi[k, 0] != 0.0 or xi[k, 1] != 0.0 or xi[k, 2] != 0.0:
                a[m] = new_index[i]
                b[m] = new_index[nbr[k]]
                s[m, 0] = xi[k, 0]
                s[m, 1] = xi[k, 1]
                s[m, 2] = xi[k, 2]
                m += 1
    return a, b, s


@njit(cache=True)
def insert_history(a, b, springs, offsets, nbr, image, xi):
    """Put each spring (a, b, xi_ab) into the list slot of its pair; returns how many were lost.

    ``xi_ab`` is a's contact-point displacement relative to b; stored under row min(a, b), so
    it changes sign when a > b. A pair missing from the list (it can only be one that has
    separated beyond the skin) loses its spring.
    """
    xi[:] = 0.0
    lost = 0
    for m in range(a.shape[0]):
        p, q, sign = a[m], b[m], 1.0
        if p > q:
            p, q, sign = q, p, -1.0
        found = False
        for k in range(offsets[p], offsets[p + 1]):
            if nbr[k] == q:
                xi[k, 0] = sign * springs[m, 0]
                xi[k, 1] = sign * springs[m, 1]
                xi[k, 2] = sign * springs[m, 2]
                image[k] |= TOUCHED
                found = True
                break
        if not found:
            lost += 1
    return lost


@njit(cache=True)
def spill_rows(chunks, offsets, nbr):
    """Rows outside its own range that each chunk's pairs write (the ``j`` of a half list).

    Returns ``(spill_start, spill)``: chunk t's sorted rows are
    ``spill[spill_start[t]:spill_start[t + 1]]``. The integrator adds exactly these entries of
    the other chunks' force buffers to a chunk's own rows, so no thread reads the (zero) rest of
    another thread's buffer (cross-core cache traffic: ~20 us per step at N = 4000, 2 threads).
    """
    n_chunks = chunks.shape[0] - 1
    n = offsets.shape[0] - 1
    mark = np.full(n, -1, dtype=np.int64)
    count = np.zeros(n_chunks + 1, dtype=np.int64)
    for t in range(n_chunks):
        _mark_spill(chunks, offsets, nbr, t, mark)
        for j in range(n):
            if mark[j] == t:
                count[t + 1] += 1
    for t in range(n_chunks):
        count[t + 1] += count[t]
    spill = np.empty(count[n_chunks], dtype=np.int64)
    mark[:] = -1
    for t in range(n_chunks):
        _mark_spill(chunks, offsets, nbr, t, mark)
        m = count[t]
        for j in range(n):  # ascending rows
            if mark[j] == t:
                spill[m] = j
                m += 1
    return count, spill


@njit(cache=True)
def _mark_spill(chunks, offsets, nbr, t, mark):
    for i in range(chunks[t], chunks[t + 1]):
        for k in range(offsets[i], offsets[i + 1]):
            j = nbr[k]
            if j < chunks[t] or j >= chunks[t + 1]:
                mark[j] = t


def balanced_chunks(offsets: np.ndarray, n_chunks: int) -> np.ndarray:
    """Row ranges of ``n_chunks`` chunks with about equal work (pairs + rows), int64 (n+1,)."""
    n = len(offsets) - 1
    work = offsets.astype(np.float64) + np.arange(n + 1)
    targets = work[-1] * np.arange(n_chunks + 1) / n_chunks
    bounds = np.searchsorted(work, targets).astype(np.int64)
    bounds[0], bounds[-1] = 0, n
    return np.maximum.accumulate(bounds)
