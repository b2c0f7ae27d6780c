"""pytest of the Python bindings: dthsim.run equals the MCAP file of `dthsim run`."""

import os
import pathlib
import subprocess

import numpy as np
import pytest

import dthsim

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "scenarios" / "paper-l4-60m.toml"
BIN = os.environ.get("DTHSIM_BIN", str(ROOT / "target" / "release" / "dthsim"))


@pytest.fixture(scope="module")
def mcap_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "run.mcap"
    subprocess.run([BIN, "run", str(SCENARIO), "--duration", "0.06", "-o", str(out)], check=True, capture_output=True)
    return out


def test_run_equals_the_mcap_file(mcap_run):
    r = dthsim.run(SCENARIO, duration=0.06)
    f = dthsim.load_mcap(mcap_run)
    probes = f["/probes"]
    assert r.stress_pa.shape == (4, len(r.t_s))
    assert probes["stress_pa"].shape == (len(r.t_s), 4)
    np.testing.assert_array_equal(probes["t_s"], r.t_s)
    # Same case, step and sampling: equal to the JSON round trip (shortest round-trip
    # printing is exact), so 1e-12 relative is a bound with room.
    scale = np.maximum(np.abs(r.stress_pa.T), 1.0)
    assert np.max(np.abs(probes["stress_pa"] - r.stress_pa.T) / scale) <= 1e-12
    assert np.max(np.abs(probes["u_rel_m"] - r.u_rel_m.T)) <= 1e-12 * np.max(np.abs(r.u_rel_m))
    np.testing.assert_allclose(f["/force"]["bottom_force_n"], r.force_n, rtol=1e-12, atol=0)
    assert r.stress("x0.3l").shape == r.t_s.shape
    assert f["metadata"]["run_status"]
    assert f["skipped_non_json"]["/scene"] > 0


def test_bad_input_is_a_value_error(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(SCENARIO.read_text().replace("length_m = 60.0", "length_m = -5.0"))
    with pytest.raises(ValueError, match="length_m"):
        dthsim.run(bad, duration=0.01)
    with pytest.raises(ValueError, match="duration_s"):
        dthsim.run(SCENARIO, duration=-1.0)
    with pytest.raises(OSError):
        dthsim.load_mcap(tmp_path / "missing.mcap")
    with pytest.raises(KeyError, match="x0.3l"):
        dthsim.run(SCENARIO, duration=0.01).stress("nope")
