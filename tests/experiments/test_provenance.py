"""Where an episode ran: the platform its record names."""

from __future__ import annotations

from pathlib import Path

import numpy

from cluttersearch.experiments.provenance import LIBRARIES, _cpu_model, platform_info


def test_platform_info_names_the_machine_and_the_libraries() -> None:
    info = platform_info()
    assert set(info) == {"machine", "cpu", "system", "python", "libraries"}
    assert set(info["libraries"]) == set(LIBRARIES)
    assert info["libraries"]["numpy"] == numpy.__version__
    assert info["python"].count(".") == 2


def test_cpu_model_is_read_from_cpuinfo(tmp_path: Path) -> None:
    cpuinfo = tmp_path / "cpuinfo"
    cpuinfo.write_text("processor\t: 0\nvendor_id\t: X\nmodel name\t: Example CPU 9000\n")
    assert _cpu_model(cpuinfo) == "Example CPU 9000"


def test_cpu_model_without_cpuinfo_falls_back(tmp_path: Path) -> None:
    assert isinstance(_cpu_model(tmp_path / "absent"), str)  # platform.processor(), or ""
