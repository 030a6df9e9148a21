"""``granmix export RUN --vtk | --lammps-dump [--every K]``: files that ParaView's own reader
(VTK's XML PolyData reader) and the LAMMPS dump parser read back to the snapshots' values."""

import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from granmix.cli.app import main
from granmix.snapshots import SnapshotWriter, read_lammps_dump


@pytest.fixture
def run_dir(tmp_path, snap):
    frames = [snap.make_frame(k, n=20, time=0.1 * k) for k in range(5)]
    with SnapshotWriter(tmp_path / "snapshots.h5", snap.run_attrs()) as w:
        for f in frames:
            w.write(f)
    (tmp_path / "run.json").write_text(json.dumps({"dt": 1e-3}))
    return tmp_path, frames


def test_vtk_export_is_read_by_vtk_itself(run_dir):
    vtk = pytest.importorskip("vtk")
    from vtk.util.numpy_support import vtk_to_numpy

    folder, frames = run_dir
    assert main(["export", str(folder), "--vtk", "--every", "2"]) == 0
    pvd = folder / "vtk" / "particles.pvd"
    sets = ET.parse(pvd).getroot().findall("Collection/DataSet")
    assert [float(s.get("timestep")) for s in sets] == pytest.approx([0.0, 0.2, 0.4])
    for k, entry in zip((0, 2, 4), sets, strict=True):
        reader = vtk.vtkXMLPolyDataReader()
        reader.SetFileName(str(folder / "vtk" / entry.get("file")))
        reader.Update()
        poly = reader.GetOutput()
        p = frames[k].particles
        assert poly.GetNumberOfPoints() == len(p.id) and poly.GetNumberOfVerts() == len(p.id)
        np.testing.assert_array_equal(vtk_to_numpy(poly.GetPoints().GetData()), p.position)
        data = poly.GetPointData()
        np.testing.assert_array_equal(vtk_to_numpy(data.GetArray("radius")), p.radius)
        np.testing.assert_array_equal(vtk_to_numpy(data.GetArray("velocity")), p.velocity)


def test_lammps_dump_export_every_k_with_the_run_time_step(run_dir):
    folder, frames = run_dir
    assert main(["export", str(folder), "--lammps-dump", "--every", "3"]) == 0
    atoms = read_lammps_dump(folder / "dump" / "atoms.dump")
    contacts = read_lammps_dump(folder / "dump" / "contacts.dump")
    # snapshots 0 and 3, timesteps = time / dt with run.json's dt = 1 ms
    assert [b.timestep for b in atoms] == [0, 300] == [b.timestep for b in contacts]
    np.testing.assert_array_equal(atoms[1].columns["x"], frames[3].particles.position[:, 0])


@pytest.mark.parametrize("args, needle", [
    (["--vtk", "--lammps-dump"], "exactly one of --vtk or --lammps-dump"),
    ([], "exactly one of --vtk or --lammps-dump"),
    (["--vtk", "--every", "0"], "--every: got 0"),
])
def test_bad_export_requests_are_one_line(run_dir, capsys, args, needle):
    folder, _ = run_dir
    assert main(["export", str(folder), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]
