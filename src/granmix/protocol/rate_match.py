"""Matching the drive to a target inertial number in a cell with plates
(docs/protocol.md#matching-the-target-inertial-number).

In the plane-shear cell the drive V is chosen from the target I with the plate gap h,
``V = I h sqrt(P / rho_s) / D43``, but the bed does not shear at V / h: the plates slip (the
bulk line misses the plates' speeds by 6-18 % of V at each side, docs/servo.md#target-i-and-slip)
and the bed dilates after V is set, so the bulk lands 10-35 % below the target. With matching
on (opt-in), the protocol measures the bulk after every transient chunk (the coarse-grained
shear rate and pressure of the analysed region, as ``granmix cg`` measures one frame) and, once
the steady-state test passes (or the transient reaches its cap), computes the bulk inertial
number of the last window

    I_bulk = <|gammadot|> D43 / sqrt(<P> / rho_s)       (means over its STEADY_CHUNKS chunks)

If it misses the target by more than ``TOLERANCE``, the drive is set from the bed's response
measured in the last ``RESPONSE_WINDOWS`` windows: each window k gives the ratio
``s_k = I_bulk,k / V_k`` (at fixed P the bulk shear rate is nearly proportional to V: the slip
fraction changes little with V), and

    V <- I_target / mean_k(s_k)        (k over the last RESPONSE_WINDOWS windows)

clipped to a factor ``MAX_FACTOR`` of the current V. Averaging two windows matters: in a cell of
a few hundred grains the bulk shear rate wanders by ~10 % from one strain unit to the next (the
block error of a 2-strain sampling window of I is ~9 % in a 479-grain cell), so one window alone
would chase that noise. Older windows are left out because the response drifts as the bed
evolves: the first window after the start follows the dilation of the compacted packing, and at
I = 0.5 in a 1914-grain cell it read s twice the later windows' (I_bulk 0.70 at V = 8.9 m/s,
then 0.26-0.38 at 6.3-9.3 m/s), which an average over all windows carried to the end
(docs/servo.md#matching-measured). The protocol ramps to the new V and waits for a new steady
state; at most ``MAX_ITERATIONS`` times, then it samples at the last V and the run's warnings
say how far the bulk I is (granmix.rheology.quality).
"""

from __future__ import annotations

import math

#: Accept a window whose bulk I is within this fraction of the target: half the 10 % a wall-cell
#: run should land within. In a 479-grain cell the readings of one run scatter by 10-40 %
#: between windows, so there the matching mostly ends by its iteration cap
#: (docs/servo.md#matching-measured).
TOLERANCE = 0.05
MAX_ITERATIONS = 3
#: Windows whose response sets the next drive: the last two (module docstring).
RESPONSE_WINDOWS = 2
#: The largest change of V in one iteration (a localised first window may read a tiny I).
MAX_FACTOR = 2.0


def window_inertial_number(window: list[dict], D43: float, rho_s: float) -> float:
    """I_bulk of a steady window: ``window`` holds one {"gammadot" [1/s], "P" [Pa]} per chunk.
    NaN when the window holds no finite, positive pressure."""
    rates = [abs(w["gammadot"]) for w in window if math.isfinite(w["gammadot"])]
    pressures = [w["P"] for w in window if math.isfinite(w["P"])]
    if not rates or not pressures:
        return math.nan
    P = sum(pressures) / len(pressures)
    if not P > 0:
        return math.nan
    return (sum(rates) / len(rates)) * D43 / math.sqrt(P / rho_s)


def matched_drive(tried: list[dict], I_target: float) -> float | None:
    """The drive to ramp to [m/s] (module docstring), or None to sample at the last one.

    ``tried``: every steady window so far, oldest first, each {"V" [m/s], "I_bulk"} (I_bulk
    None or NaN when it could not be measured). None when the last window is within
    TOLERANCE, the iterations are used up, or no window was measured."""
    last = tried[-1]
    if len(tried) > MAX_ITERATIONS or not _usable(last["I_bulk"]):
        return None
    if abs(I_target / last["I_bulk"] - 1.0) <= TOLERANCE:
        return None
    response = [t["I_bulk"] / t["V"] for t in tried if _usable(t["I_bulk"]) and t["V"] > 0]
    response = response[-RESPONSE_WINDOWS:]
    V = I_target / (sum(response) / len(response))
    return min(max(V, last["V"] / MAX_FACTOR), last["V"] * MAX_FACTOR)


def _usable(I_bulk) -> bool:
    return I_bulk is not None and math.isfinite(I_bulk) and I_bulk > 0
