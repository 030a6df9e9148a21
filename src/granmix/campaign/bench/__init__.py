"""The engine's speed benchmark behind ``granmix bench`` (benchmarks/README.md): the canonical
shear-LE problem, its states and contact count (:mod:`.problem`) and the runner that times the
engine on it (:mod:`.runner`). The side-by-side comparisons with LAMMPS live in benchmarks/."""

from granmix.campaign.bench.problem import (
    SHARED_STATE_NAME,
    ShearLE,
    bench_state,
    compressed,
    contact_number,
    load_state,
    make_simulation,
    preshear,
    random_state,
    shared_dir,
    shared_state_path,
)
from granmix.campaign.bench.runner import (
    array_bytes,
    kernel_split,
    machine_info,
    results_table,
    run_bench,
    time_engine,
)

__all__ = ["SHARED_STATE_NAME", "ShearLE", "array_bytes", "bench_state", "compressed",
           "contact_number", "kernel_split", "load_state", "machine_info", "make_simulation",
           "preshear", "random_state", "results_table", "run_bench", "shared_dir",
           "shared_state_path", "time_engine"]
