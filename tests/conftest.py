"""Fixtures shared across test folders."""

import os
import subprocess

import pytest


@pytest.fixture
def mount_tmpfs(tmp_path):
    """``mount_tmpfs("3m")``: a real small file system under tmp_path, unmounted afterwards
    (needs root and mount rights; the test is skipped otherwise)."""
    mounted = []

    def mount(size: str):
        mnt = tmp_path / f"mnt{len(mounted)}"
        mnt.mkdir()
        if os.geteuid() != 0 or subprocess.run(
                ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(mnt)],
                capture_output=True).returncode != 0:
            pytest.skip("cannot mount a small tmpfs here")
        mounted.append(mnt)
        return mnt

    try:
        yield mount
    finally:
        for mnt in mounted:
            subprocess.run(["umount", str(mnt)], check=True)
