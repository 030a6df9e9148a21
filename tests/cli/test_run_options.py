"""``granmix run`` options that are checked before any DEM runs (in-process, no engine)."""

from granmix.cli.app import main

CONFIG = '[state]\ninertial_number = 0.1\n'


def test_mpi_ranks_go_through_the_config_checks(tmp_path, capsys):
    (tmp_path / "c.toml").write_text(CONFIG)
    code = main(["run", str(tmp_path / "c.toml"), "--out", str(tmp_path / "r"), "--mpi", "2"])
    err = capsys.readouterr().err
    assert code == 2 and "engine.mpi > 1 needs engine.backend = 'lammps'" in err
    assert "Traceback" not in err and not (tmp_path / "r" / "run.json").exists()


def test_lammps_refuses_the_numba_defaults_by_name(tmp_path, capsys):
    (tmp_path / "c.toml").write_text(CONFIG + '[engine]\nbackend = "lammps"\n')
    code = main(["run", str(tmp_path / "c.toml"), "--out", str(tmp_path / "r")])
    assert code == 2 and "engine.integrator = 'symplectic_euler'" in capsys.readouterr().err


def test_sweep_help_shows_the_table_name(capsys):
    try:
        main(["sweep", "--help"])
    except SystemExit:
        pass
    assert "[sweep] table" in capsys.readouterr().out
