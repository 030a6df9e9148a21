"""The protocol state machine on a scripted driver (no engine): the phase lengths it asks for,
the steady-state decision, the sampling count, the run.json keys per cell, and the clear error
of a zero shear rate."""

import math
import subprocess
import sys

import pytest

from granmix.core.errors import InputError
from granmix.protocol import ENGINES, ProtocolRun, ProtocolSpec
from granmix.protocol.machine import COMPACTION_CHUNKS, RAMP_CHUNKS
from granmix.protocol.steady import STEADY_CHUNKS

DT = 1e-4  # [s]
GAP = 0.05  # [m]


class ScriptedDriver:
    """A cell whose stresses and series are given functions of the chunk count."""

    capabilities = ENGINES["numba"]
    dt = DT

    def __init__(self, surface="plate", granularity=1, gap=GAP, drift=0.0):
        self.surface, self.granularity, self._gap, self.drift = surface, granularity, gap, drift
        self.chunks, self.drives, self.snapshots, self.steps, self.shear_started = [], [], [], 0, 0

    def gap(self):
        return self._gap

    def set_drive(self, V):
        self.drives.append(V)

    def start_shear(self):
        self.shear_started += 1

    def segment(self, n_steps, at_most):
        return n_steps

    def begin_chunk(self, n_steps):
        self.chunks.append(n_steps)

    def advance(self, n_steps):
        self.steps += n_steps

    def end_chunk(self):
        stress = {"normal_stress": 2000.0}
        if self.surface == "plate":
            stress["shear_stress"] = 1000.0 * (1.0 + self.drift * len(self.chunks))
        return stress

    def steady_series(self, stress):
        return {"velocity": 1.0 + self.drift * len(self.chunks)}

    def snapshot(self, index):
        self.snapshots.append(index)

    def time(self):
        return self.steps * DT

    def contact_number(self):
        return 4.0


def _spec(**over):
    base = dict(pressure=2000.0, D43=0.005, rho_s=1000.0, top_speed=None, inertial_number=0.1,
                compaction_time=10.0, ramp_strain=0.1, steady_window_strain=1.0,
                steady_rel_tol=0.05, max_transient_strain=5.0, interval_strain=0.1,
                interval_time=None, window_strain=1.0, window_time=None)
    return ProtocolSpec(**{**base, **over})


def test_phases_ask_for_the_lengths_the_spec_gives():
    spec, driver = _spec(), ScriptedDriver()
    result = ProtocolRun(spec, driver).run_to_end()
    t_p = 0.005 * math.sqrt(1000.0 / 2000.0)
    V = 0.1 * GAP * math.sqrt(2000.0 / 1000.0) / 0.005  # I H sqrt(P / rho_s) / D43
    rate = V / GAP
    compaction = round(10.0 * t_p / DT) // COMPACTION_CHUNKS
    ramp = [round(0.1 / RAMP_CHUNKS / (rate * k / RAMP_CHUNKS) / DT) for k in range(1, 11)]
    transient = round(1.0 / STEADY_CHUNKS / rate / DT)
    every = round(0.1 / rate / DT)
    n_snap = round(round(1.0 / rate / DT) / every)  # window / interval
    # stationary series: steady after exactly STEADY_CHUNKS transient chunks
    expected = ([compaction] * COMPACTION_CHUNKS + ramp + [transient] * STEADY_CHUNKS
                + [every] * (n_snap - 1))
    assert driver.chunks == expected
    assert driver.shear_started == 1
    assert driver.drives == pytest.approx([V * k / RAMP_CHUNKS for k in range(1, 11)])
    assert driver.snapshots == list(range(n_snap)) and result.n_snapshots == n_snap == 10
    assert result.steady and result.top_speed == pytest.approx(V)
    assert result.sampling_strain == pytest.approx((n_snap - 1) * every * DT * rate)


def test_a_drifting_series_samples_after_the_longest_transient():
    driver = ScriptedDriver(drift=0.02)  # +2 % per chunk: never within 5 % over 10 chunks
    result = ProtocolRun(_spec(max_transient_strain=2.0), driver).run_to_end()
    assert not result.steady
    assert result.steady_strain - 0.1 == pytest.approx(2.0, abs=0.1 + 1e-9)  # ramp + transient


def test_a_driver_granularity_rounds_every_chunk():
    driver = ScriptedDriver(surface="box", granularity=20)
    ProtocolRun(_spec(), driver).run_to_end()
    assert all(n % 20 == 0 and n > 0 for n in driver.chunks)


def test_run_json_keys_follow_the_cell_not_the_engine():
    plate = ProtocolRun(_spec(), ScriptedDriver("plate")).run_to_end().to_json()
    box = ProtocolRun(_spec(), ScriptedDriver("box")).run_to_end().to_json()
    assert plate["plate_friction"] == pytest.approx(0.5)
    assert set(plate) - set(box) == {"plate_normal_stress", "plate_friction"}
    assert set(box) - set(plate) == {"box_normal_stress"}
    assert box["pressure_error"] == 0.0


@pytest.mark.parametrize("gap", [0.0, -1e-3])
def test_zero_shear_rate_is_a_clear_error(gap):
    with pytest.raises(InputError, match="V / gap > 0"):
        ProtocolRun(_spec(), ScriptedDriver(gap=gap)).run_to_end()


def test_the_protocol_imports_without_numba_or_pydantic():
    code = ("import sys, granmix.protocol; "
            "print(sorted({'numba', 'pydantic', 'granmix.engine'} & set(sys.modules)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"


def _slipping_bulk(driver, slip, pressure=2000.0):
    """measure(): a bulk that shears at slip(V) V / gap under ``pressure`` (plates slipping)."""
    def measure():
        V = driver.drives[-1] if driver.drives else 0.0
        return {"mu": 0.4, "phi": 0.58, "gammadot": slip(V) * V / GAP, "P": pressure}
    return measure


def test_matching_rescales_the_drive_until_the_bulk_i_is_the_target():
    """A bulk that slips by 25-35 % (more at higher V) and reads P 10 % low: the protocol
    ramps to a rescaled V after each steady window until the window's bulk I is within the
    tolerance, then samples at that V."""
    from granmix.protocol.rate_match import MAX_ITERATIONS, TOLERANCE

    spec, driver = _spec(match_inertial_number=True), ScriptedDriver()
    V0 = 0.1 * GAP * math.sqrt(2000.0 / 1000.0) / 0.005

    def slip(V):
        return 0.7 - 0.1 * math.log(V / V0)

    run = ProtocolRun(spec, driver, measure=_slipping_bulk(driver, slip, pressure=1800.0))
    result = run.run_to_end()
    tried = result.to_json()["inertial_matching"]
    assert 2 <= len(tried) <= MAX_ITERATIONS + 1
    first, last = tried[0], tried[-1]
    assert first["V"] == pytest.approx(V0) and first["I_bulk"] < 0.8 * 0.1
    assert abs(last["I_bulk"] / 0.1 - 1.0) <= TOLERANCE
    bulk_I = slip(result.top_speed) * result.top_speed / GAP * 0.005 / math.sqrt(1800 / 1000)
    assert bulk_I == pytest.approx(last["I_bulk"])  # it samples at the accepted V
    # each new ramp starts from the V the bed had (no jump back to 0)
    restart = driver.drives.index(first["V"]) + 1
    assert first["V"] < driver.drives[restart] <= tried[1]["V"]


def test_matching_accepts_a_bulk_on_target_and_clips_a_wild_first_window():
    from granmix.protocol.rate_match import MAX_FACTOR

    spec = _spec(match_inertial_number=True)
    driver = ScriptedDriver()
    result = ProtocolRun(spec, driver, measure=_slipping_bulk(driver, lambda V: 1.0)).run_to_end()
    assert len(result.inertial_matching) == 1  # V / gap is the bulk rate: nothing to match
    driver = ScriptedDriver()
    localised = _slipping_bulk(driver, lambda V: 0.05)  # a first window reading I / 20
    run = ProtocolRun(spec, driver, measure=localised)
    run.run_to_end()
    Vs = [m["V"] for m in run.matching]
    assert Vs[1] == pytest.approx(MAX_FACTOR * Vs[0])


def test_matching_forgets_a_first_window_that_read_the_start_transient():
    """A bed whose first window, at the start speed, reads a response 2.8x the later one (the
    dilation after the start) and then slips at a steady 50 %: the drive set from the last two
    windows reaches the target within the iterations; the mean over all windows would end at 0.63
    of it (measured with RESPONSE_WINDOWS unbounded)."""
    from granmix.protocol.rate_match import MAX_ITERATIONS, TOLERANCE

    spec, driver = _spec(match_inertial_number=True), ScriptedDriver()
    V0 = 0.1 * GAP * math.sqrt(2000.0 / 1000.0) / 0.005

    def slip(V):
        return 1.4 if V == V0 else 0.5

    result = ProtocolRun(spec, driver, measure=_slipping_bulk(driver, slip)).run_to_end()
    tried = result.to_json()["inertial_matching"]
    assert len(tried) <= MAX_ITERATIONS + 1
    assert tried[0]["I_bulk"] == pytest.approx(0.14)
    assert abs(tried[-1]["I_bulk"] / 0.1 - 1.0) <= TOLERANCE


def test_matching_needs_a_measure_and_a_target_inertial_number():
    with pytest.raises(InputError, match="protocol.match_inertial_number"):
        ProtocolRun(_spec(match_inertial_number=True), ScriptedDriver())
    with pytest.raises(InputError, match="protocol.match_inertial_number"):
        ProtocolRun(_spec(match_inertial_number=True, inertial_number=None, top_speed=0.1),
                    ScriptedDriver(), measure=lambda: {})
