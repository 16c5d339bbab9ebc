"""The learner and the simulations know nothing of the web."""

from __future__ import annotations

import subprocess
import sys


def test_importing_alex_and_sim_loads_neither_fastapi_nor_viser():
    code = (
        "import sys, alex, sim, sim.mountain_car, sim.experiments.mountain_car, sim.__main__\n"
        "bad = [m for m in ('fastapi', 'viser', 'uvicorn', 'starlette') if m in sys.modules]\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_alex_imports_numpy_only():
    code = (
        "import sys; before = set(sys.modules); import alex\n"
        "new = {m.split('.')[0] for m in set(sys.modules) - before}\n"
        "assert new <= {'alex', 'numpy'} | set(sys.stdlib_module_names), new\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_devices_import_alex_paho_and_numpy_only():
    code = (
        "import sys; before = set(sys.modules)\n"
        "import devices.device, devices.link, devices.cli, devices.mosquitto\n"
        "new = {m.split('.')[0] for m in set(sys.modules) - before}\n"
        "assert new <= {'devices', 'alex', 'numpy', 'paho'} | set(sys.stdlib_module_names), new\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
