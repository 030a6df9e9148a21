"""LAMMPS dump (OVITO) and VTK (ParaView) exports, parsed back."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from granmix.core import Box, Frame
from granmix.snapshots import (
    SnapshotFormatError,
    frame_from_dump,
    read_lammps_dump,
    read_vtk_arrays,
    write_lammps_dump,
    write_lammps_local_dump,
    write_pvd,
    write_vtk_contacts,
    write_vtk_particles,
)


def test_dump_header_of_a_wall_cell(tmp_path, snap):
    frame = snap.make_frame(0, n=4)
    write_lammps_dump(tmp_path / "d.dump", frame, timesteps=[1200])
    lines = (tmp_path / "d.dump").read_text().splitlines()
    assert lines[:6] == ["ITEM: TIME", "0.125", "ITEM: TIMESTEP", "1200",
                         "ITEM: NUMBER OF ATOMS", "4"]
    assert lines[6] == "ITEM: BOX BOUNDS pp ff pp"
    assert [float(v) for v in lines[8].split()] == [-0.001, 0.1]
    assert lines[10] == ("ITEM: ATOMS id type radius x y z vx vy vz omegax omegay omegaz "
                         "mass frozen")
    assert len(lines) == 11 + 4


def test_dump_round_trip_is_exact(tmp_path, snap):
    frames = [snap.make_frame(k, time=0.5 * k) for k in range(3)]
    write_lammps_dump(tmp_path / "d.dump", frames, timesteps=[0, 100, 200])
    write_lammps_local_dump(tmp_path / "c.dump", frames, timesteps=[0, 100, 200])
    atoms, contacts = read_lammps_dump(tmp_path / "d.dump"), read_lammps_dump(tmp_path / "c.dump")
    assert [b.timestep for b in atoms] == [0, 100, 200]
    for frame, a, c in zip(frames, atoms, contacts, strict=True):
        back = frame_from_dump(a, c)
        # 17 significant digits read back to the same double: exact equality
        snap.assert_frames_identical(
            Frame(frame.time, frame.box, frame.particles, frame.contacts), back)
        assert a.columns["type"].min() >= 1  # LAMMPS types start at 1


def test_lees_edwards_box_is_written_tilted(tmp_path, snap):
    frame = snap.make_frame(1, lees_edwards=True)
    lx = frame.box.lengths[0]
    # an offset of 1.3 Lx is the same lattice as a tilt of 0.3 Lx
    box = Box(lo=frame.box.lo, hi=frame.box.hi, periodic=(True, True, True),
              xy_offset=1.3 * lx, shear_velocity=0.5)
    frame = Frame(frame.time, box, frame.particles, frame.contacts)
    write_lammps_dump(tmp_path / "le.dump", frame)
    text = (tmp_path / "le.dump").read_text().splitlines()
    assert text[6] == "ITEM: BOX BOUNDS xy xz yz pp pp pp"
    xlo_b, xhi_b, xy = map(float, text[7].split())
    assert xy == pytest.approx(0.3 * lx, rel=1e-12)
    # LAMMPS bounding box: xlo_bound = xlo + min(0, xy), xhi_bound = xhi + max(0, xy)
    assert xlo_b == pytest.approx(box.lo[0], abs=1e-15)
    assert xhi_b == pytest.approx(box.hi[0] + 0.3 * lx, rel=1e-12)
    back = read_lammps_dump(tmp_path / "le.dump")[0].box()
    np.testing.assert_allclose(back.hi, box.hi, rtol=1e-14)
    assert back.periodic == (True, True, True)
    assert back.xy_offset == pytest.approx(0.3 * lx, rel=1e-12)


def test_empty_contacts_local_dump(tmp_path, snap):
    frame = snap.make_frame(2, m=0)
    write_lammps_dump(tmp_path / "d.dump", frame)
    write_lammps_local_dump(tmp_path / "c.dump", frame)
    (atoms,), (contacts,) = read_lammps_dump(tmp_path / "d.dump"), read_lammps_dump(
        tmp_path / "c.dump")
    assert len(contacts.columns["id1"]) == 0
    back = frame_from_dump(atoms, contacts)
    assert back.contacts.force.shape == (0, 3) and len(back.particles) == len(frame.particles)


def test_malformed_dump_names_the_line(tmp_path, snap):
    write_lammps_dump(tmp_path / "d.dump", snap.make_frame(0, n=5))
    lines = (tmp_path / "d.dump").read_text().splitlines()
    (tmp_path / "bad.dump").write_text("\n".join(lines[:-2]) + "\n")  # two atoms missing
    with pytest.raises(SnapshotFormatError, match="announces 5 rows, file has 3"):
        read_lammps_dump(tmp_path / "bad.dump")


def test_vtk_particles_read_back_exactly(tmp_path, snap):
    frame = snap.make_frame(3, n=50)
    write_vtk_particles(tmp_path / "p.vtp", frame)
    raw = (tmp_path / "p.vtp").read_bytes()
    head = raw[:raw.index(b"<AppendedData")].decode() + "</VTKFile>"
    root = ET.fromstring(head.replace("</PolyData>\n", "</PolyData>"))
    piece = root.find("PolyData/Piece")
    assert piece.get("NumberOfPoints") == "50" and piece.get("NumberOfVerts") == "50"
    names = {d.get("Name") for d in root.iter("DataArray")}
    assert {"radius", "velocity", "omega", "phase", "frozen", "id"} <= names
    arrays = read_vtk_arrays(tmp_path / "p.vtp")
    p = frame.particles
    np.testing.assert_array_equal(arrays["Points"], p.position)
    for name in ("radius", "velocity", "omega", "mass", "phase", "id"):
        np.testing.assert_array_equal(arrays[name], getattr(p, name))
    np.testing.assert_array_equal(arrays["frozen"], p.frozen.astype(np.uint8))
    np.testing.assert_array_equal(arrays["Verts.offsets"], np.arange(1, 51))


def test_vtk_contacts_are_lines_along_the_branch(tmp_path, snap):
    frame = snap.make_frame(4, n=20, m=9)
    write_vtk_contacts(tmp_path / "c.vtp", frame)
    a = read_vtk_arrays(tmp_path / "c.vtp")
    c, x = frame.contacts, frame.particles.position
    np.testing.assert_array_equal(a["Points"][0::2], x[c.i])
    np.testing.assert_allclose(a["Points"][1::2] - a["Points"][0::2], c.branch, atol=1e-15)
    n = c.branch / np.linalg.norm(c.branch, axis=1)[:, None]
    np.testing.assert_allclose(a["normal_force"], np.abs(np.sum(c.force * n, axis=1)),
                               rtol=1e-12)
    np.testing.assert_array_equal(a["Lines.offsets"], np.arange(2, 19, 2))


def test_pvd_collection(tmp_path, snap):
    files = []
    for k in range(2):
        files.append(write_vtk_particles(tmp_path / f"p{k}.vtp", snap.make_frame(k)))
    write_pvd(tmp_path / "run.pvd", [(0.0, files[0]), (0.1, files[1])])
    root = ET.parse(tmp_path / "run.pvd").getroot()
    sets = root.findall("Collection/DataSet")
    assert [s.get("file") for s in sets] == ["p0.vtp", "p1.vtp"]
    assert [float(s.get("timestep")) for s in sets] == [0.0, 0.1]


def test_whole_run_exports(tmp_path, snap):
    from granmix.snapshots import SnapshotWriter, export_lammps_dump, export_vtk_series

    frames = [snap.make_frame(k, time=0.1 * k) for k in range(3)]
    with SnapshotWriter(tmp_path / "run.h5", snap.run_attrs()) as w:
        for f in frames:
            w.write(f)
    pvd, cpvd = export_vtk_series(tmp_path / "run.h5", tmp_path / "vtk")
    sets = ET.parse(pvd).getroot().findall("Collection/DataSet")
    assert [s.get("file") for s in sets] == [f"particles_{k:06d}.vtp" for k in range(3)]
    np.testing.assert_array_equal(read_vtk_arrays(tmp_path / "vtk" / "particles_000002.vtp")
                                  ["velocity"], frames[2].particles.velocity)
    assert len(ET.parse(cpvd).getroot().findall("Collection/DataSet")) == 3
    export_lammps_dump(tmp_path / "run.h5", tmp_path / "run.dump",
                       contacts_path=tmp_path / "run.contacts", dt=1e-3)
    atoms = read_lammps_dump(tmp_path / "run.dump")
    assert [b.timestep for b in atoms] == [0, 100, 200]
    back = frame_from_dump(atoms[1], read_lammps_dump(tmp_path / "run.contacts")[1])
    snap.assert_frames_identical(Frame(frames[1].time, frames[1].box, frames[1].particles,
                                       frames[1].contacts), back)
