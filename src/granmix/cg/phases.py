"""Per-phase fields of a mixture: each phase's share of the mixture's fields (docs/phases.md).

For the flowing grains of phase p (the mixture fields of docs/coarse-graining.md, restricted
to the phase):

- rho_p = sum_{i in p} m psi, phi_p = sum_{i in p} V psi, j_p = sum_{i in p} m v psi;
- kinetic stress share sigma^k_p = sum_{i in p} m (v - V)(v - V) psi, fluctuations about the
  *mixture's* velocity V = j / rho of the same frame, so that sum_p sigma^k_p = sigma^k exactly;
- contact stress share sigma^c_p = sum_{i in p} sum_c F_i (x) (x_i - c) int psi along the segment
  from the contact point c to the grain's centre x_i (F_i the force on i): each contact's branch
  is split at its contact point and each half goes to its own grain (the partial stress of
  Tunuguntla, Thornton & Weinhart 2016); a wall contact goes whole to its flowing grain, as in
  the mixture field, so that sum_p sigma^c_p = sigma^c;
- phase granular temperature T_p = tr <sum_{i in p} m (v - V_p)(v - V_p) psi> / (3 <rho_p>),
  fluctuations about the phase's own velocity V_p = j_p / rho_p (per frame).

Time averages: V_p = <j_p> / <rho_p>; the concentration of phase p is c_p = <phi_p> / <phi>
(its volume fraction among the solids).
"""

from __future__ import annotations

import numpy as np

from granmix.cg.fields import scatter_sources
from granmix.cg.sources import Sources, contact_points, particle_sources

PHASE_META = {
    "phase_rho": {"tail": (), "units": "kg m-3", "long_name": "phase mass density"},
    "phase_phi": {"tail": (), "units": "1", "long_name": "phase solid fraction"},
    "phase_momentum": {"tail": ("i",), "units": "kg m-2 s-1",
                       "long_name": "phase momentum density"},
    "phase_kinetic_stress": {"tail": ("i", "j"), "units": "Pa",
                             "long_name": "phase share of the kinetic stress (about the "
                                          "mixture velocity)"},
    "phase_contact_stress": {"tail": ("i", "j"), "units": "Pa",
                             "long_name": "phase share of the contact stress (branches split "
                                          "at the contact point), compression positive"},
    "phase_fluctuation_trace": {"tail": (), "units": "Pa",
                                "long_name": "trace of the phase's kinetic stress about its "
                                             "own velocity"},
}
PHASE_DERIVED_META = {
    "phase_velocity": {"tail": ("i",), "units": "m s-1", "long_name": "phase velocity "
                                                                      "<j_p>/<rho_p>"},
    "phase_concentration": {"tail": (), "units": "1",
                            "long_name": "phase volume fraction among the solids "
                                         "<phi_p>/<phi>"},
    "phase_stress": {"tail": ("i", "j"), "units": "Pa",
                     "long_name": "phase share of the total stress"},
    "phase_T": {"tail": (), "units": "m2 s-2",
                "long_name": "phase granular temperature about the phase velocity"},
}


def flowing_phase_count(frame) -> int:
    """1 + the largest phase index among the flowing grains (0 without flowing grains)."""
    p = frame.particles
    phases = np.asarray(p.phase)[~np.asarray(p.frozen)]
    return int(phases.max()) + 1 if phases.size else 0


def _rows(src: Sources, keep: np.ndarray) -> Sources:
    def take(a):
        return a[keep] if a.shape[0] else a
    return Sources(np.ascontiguousarray(src.start[keep]), np.ascontiguousarray(src.seg[keep]),
                   np.ascontiguousarray(src.w0[keep]), take(src.w1), take(src.w2))


def contact_share_sources(frame, phase: int) -> Sources:
    """Segments from each contact point to the centre of a flowing grain of ``phase``,
    weighted F (x) (x_grain - c), row-major 9 columns [N m]."""
    part = frame.particles
    frozen = np.asarray(part.frozen)
    ph = np.asarray(part.phase)
    pos = np.asarray(part.position)
    c = frame.contacts
    i, j = np.asarray(c.i), np.asarray(c.j)
    f, b, point = np.asarray(c.force), np.asarray(c.branch), contact_points(frame)
    xi = pos[i]
    starts, segs, weights = [], [], []
    # side i: force f, centre x_i; side j: force -f, centre x_i + b (the image next to i)
    for side, centre, force in ((i, xi, f), (j, xi + b, -f)):
        mine = ~frozen[side] & (ph[side] == phase)
        arm = centre[mine] - point[mine]
        starts.append(point[mine])
        segs.append(arm)
        weights.append((force[mine][:, :, None] * arm[:, None, :]).reshape(-1, 9))
    empty = np.zeros((0, 9))
    return Sources(np.ascontiguousarray(np.concatenate(starts)),
                   np.ascontiguousarray(np.concatenate(segs)),
                   np.ascontiguousarray(np.concatenate(weights)), empty, empty)


def phase_frame_fields(frame, grid, cutoff: float, n_phases: int,
                       mixture: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Per-phase densities of one frame, stacked with a leading phase axis.

    ``mixture`` is the frame's mixture fields (:func:`granmix.cg.fields.frame_fields`), for the
    mixture velocity the kinetic shares are taken about. Keys as ``PHASE_META``.
    """
    box = frame.box
    part = frame.particles
    flowing = ~np.asarray(part.frozen)
    phase_of = np.asarray(part.phase)[flowing]
    src = particle_sources(frame)
    rho = mixture["rho"]
    with np.errstate(invalid="ignore", divide="ignore"):
        V = np.where(rho[..., None] > 0, mixture["momentum"] / rho[..., None], 0.0)
    out = {name: [] for name in PHASE_META}
    for p in range(n_phases):
        dens = scatter_sources(_rows(src, phase_of == p), grid, cutoff, box)
        lead = dens.shape[:-1]
        rho_p, j_p = dens[..., 0], dens[..., 2:5]
        mvv = dens[..., 5:14].reshape(*lead, 3, 3)
        kin = (mvv - j_p[..., :, None] * V[..., None, :] - V[..., :, None] * j_p[..., None, :]
               + rho_p[..., None, None] * V[..., :, None] * V[..., None, :])
        with np.errstate(invalid="ignore", divide="ignore"):
            inv = np.where(rho_p > 0, 1.0 / rho_p, 0.0)
        own = np.trace(mvv, axis1=-2, axis2=-1) - np.sum(j_p * j_p, axis=-1) * inv
        contact = scatter_sources(contact_share_sources(frame, p), grid, cutoff, box)
        out["phase_rho"].append(rho_p)
        out["phase_phi"].append(dens[..., 1])
        out["phase_momentum"].append(j_p)
        out["phase_kinetic_stress"].append(kin)
        out["phase_contact_stress"].append(contact.reshape(*lead, 3, 3))
        out["phase_fluctuation_trace"].append(own)
    return {name: np.stack(v) for name, v in out.items()}


def derived_phase_fields(means: dict[str, np.ndarray], phi: np.ndarray) -> dict:
    """Velocity, concentration, total stress share and temperature of each phase from the
    time-averaged densities ``means`` (keys as ``PHASE_META``) and the mixture's <phi>."""
    rho = means["phase_rho"]
    with np.errstate(invalid="ignore", divide="ignore"):
        return {
            "phase_velocity": np.where(rho[..., None] > 0,
                                       means["phase_momentum"] / rho[..., None], np.nan),
            "phase_concentration": np.where(phi > 0, means["phase_phi"] / phi, np.nan),
            "phase_stress": means["phase_kinetic_stress"] + means["phase_contact_stress"],
            "phase_T": np.where(rho > 0, means["phase_fluctuation_trace"] / (3.0 * rho),
                                np.nan),
        }


def _sym_xy(s):
    return 0.5 * (s[..., 0, 1] + s[..., 1, 0])


def phase_summary(means: dict[str, np.ndarray], mixture: dict, mask: np.ndarray) -> list[dict]:
    """Each phase's shares over the analysed bins ``mask`` (YGrid profiles): concentration,
    pressure share tr(sigma_p)/tr(sigma) (total, kinetic, contact), shear-stress share
    sigma_xy,p / sigma_xy, mean x-velocity and temperature."""
    def avg(a):
        return np.mean(a[..., mask], axis=-1)

    out = []
    kin, con = means["phase_kinetic_stress"], means["phase_contact_stress"]
    tr = np.trace(mixture["stress"], axis1=-2, axis2=-1)
    p_total, xy_total = avg(tr), avg(_sym_xy(mixture["stress"]))
    for p in range(kin.shape[0]):
        tk = np.trace(kin[p], axis1=-2, axis2=-1)
        tc = np.trace(con[p], axis1=-2, axis2=-1)
        xy = _sym_xy(kin[p] + con[p])
        rho_p = means["phase_rho"][p]
        vx = np.sum(means["phase_momentum"][p][..., 0][mask]) / np.sum(rho_p[mask])
        out.append({
            "phase": p,
            "concentration": float(np.sum(means["phase_phi"][p][mask])
                                   / np.sum(mixture["phi"][mask])),
            "pressure_share": float(avg(tk + tc) / p_total),
            "kinetic_pressure_share": float(avg(tk) / p_total),
            "contact_pressure_share": float(avg(tc) / p_total),
            "shear_stress_share": float(avg(xy) / xy_total) if xy_total != 0 else None,
            "velocity_x": float(vx),
            "T": float(np.sum(means["phase_fluctuation_trace"][p][mask])
                       / (3.0 * np.sum(rho_p[mask]))),
        })
    return out
