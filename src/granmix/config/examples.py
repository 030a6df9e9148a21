"""Annotated example configs (``granmix run --example NAME``)."""

from __future__ import annotations

from granmix.core.errors import InputError

SIMPLE_SHEAR = """\
# granmix run config: plane shear of a monodisperse 5 mm bed, no gravity (docs/cells.md).
# Units: SI unless the key says otherwise; cell lengths in D43; protocol times in
# t_p = D43 sqrt(rho_s / P) or in shear strain. Every key is optional but [state].
seed = 1                        # reproducible packing and run

[mixture]                       # phases by volume fraction (or diameter_file = "psd.txt")
psd_weighting = "number"        # delta and S over the number PSD (paper) or "volume"
[[mixture.phase]]
diameter_mm = 5.0               # d [mm]
density = 1050.0                # rho [kg/m^3]
friction = 0.53                 # mu_p [-]
restitution = 0.6               # e [-]
fraction = 1.0                  # eps_i, volume fraction [-]

[cell]
kind = "plane_shear"            # rough frozen-grain plates; or "lees_edwards" (no walls)
length_x = 8.0                  # Lx [D43] (paper-like default 10)
length_z = 8.0                  # Lz [D43] (default 10)
bed_height = 12.0               # H between the plates [D43] (default 20)
plate_layers = 2                # 1 or 2 frozen layers per plate (2: less slip, paper)
gravity = "none"                # "none" | "vertical" (along -y) | "slope" (tilted by slope_angle)

[state]
pressure = 2000.0               # P [Pa] held by the top-plate servo
inertial_number = 0.1           # target I (or top_speed = ... [m/s])

[protocol]
compaction_time = 30.0          # [t_p] under P with shear off
ramp_strain = 0.2               # linear ramp of the plate speed [strain]
steady_window_strain = 1.0      # drift window of the steady-state criterion [strain]
steady_rel_tol = 0.05           # allowed drift between the window's halves [-]
max_transient_strain = 6.0      # sample anyway after this much strain (run.json says so)

[sampling]
interval_strain = 0.05          # one snapshot per 0.05 strain (or interval_time [s])
window_strain = 2.0             # sampling window (or window_time [s]; the paper: 2-4 s)

[engine]
dt_factor = 50.0                # dt = t_c / 50 (refused below 10)
integrator = "symplectic_euler" # MFIX default; or "velocity_verlet"
max_overlap_fraction = 0.05     # stop with a diagnosis if an overlap exceeds 5 % of d
[engine.contact]
normal = "hooke"                # linear spring-dashpot (MFIX); Hertz: Python API only
kappa = 1e4                     # k_n = kappa P d (paper)

[checkpoint]                    # for `granmix run ... --resume` after a kill or Ctrl-C
every_minutes = 10.0            # wall time between checkpoints [min] (or every_steps = ...)
keep = 2                        # newest checkpoints kept (>= 2: a damaged one falls back)

[analysis]
cutoff = 2.0                    # Lucy kernel cutoff c [D43]
wall_exclusion = 3.0            # excluded distance from each plate [D43]
"""

EXAMPLES = {"simple-shear": SIMPLE_SHEAR}


def example(name: str) -> str:
    """The annotated example config ``name``."""
    try:
        return EXAMPLES[name]
    except KeyError:
        raise InputError("--example", name, ", ".join(sorted(EXAMPLES))) from None
