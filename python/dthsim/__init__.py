"""dthsim for Python: run a drill-string scenario into numpy arrays, load dthsim MCAP files.

    import dthsim
    r = dthsim.run("scenarios/paper-l4-60m.toml", duration=1.0)
    r.t_s                 # sample times, s (numpy array)
    r.stress("x0.3l")     # stress at the probe called x0.3l, Pa
    r.stress_pa           # all probes: shape (probes, samples)
    f = dthsim.load_mcap("out/paper-l4-60m.mcap")
    f["/probes"]["stress_pa"]   # shape (messages, probes)

The engine is the Rust crate (`dthsim::run`, the same case, time step and sampling as the
`dthsim run` command), so these arrays equal the values in the MCAP file of the same run.
Errors carry dthsim's one-line messages: ValueError for bad input, OSError for unreadable
files, RuntimeError for a run that failed.
"""

import numpy as np

from . import _native

__all__ = ["run", "load_mcap", "Results", "__version__"]
__version__ = _native.__version__

_SERIES = (
    "t_s",
    "force_n",
    "kinetic_relative_j",
    "kinetic_rigid_j",
    "strain_j",
    "dissipated_j",
    "work_j",
    "residual_j",
    "probe_depth_m",
)
_PER_PROBE = ("stress_pa", "u_rel_m", "v_rel_m_s")


class Results:
    """Histories of one run. Arrays: `t_s` (samples), `force_n` and the energy terms (samples),
    `stress_pa`, `u_rel_m`, `v_rel_m_s` (probes x samples); `probe_names`, `probe_depth_m`;
    scalars `dt_s`, `elements`, `steps`, `interrupted`, `max_relative_energy_residual`."""

    def __init__(self, d):
        for k, v in d.items():
            if k in _SERIES:
                v = np.asarray(v, dtype=float)
            elif k in _PER_PROBE:
                v = np.asarray(v, dtype=float).reshape(len(d["probe_names"]), len(d["t_s"]))
            setattr(self, k, v)

    def probe(self, name):
        """Index of the probe called `name` (KeyError naming the probes if there is none)."""
        try:
            return self.probe_names.index(name)
        except ValueError:
            raise KeyError(f"no probe {name!r}; probes: {', '.join(self.probe_names)}") from None

    def stress(self, name):
        """Stress history at the probe called `name`, Pa (tension positive)."""
        return self.stress_pa[self.probe(name)]

    def to_pandas(self):
        """A DataFrame indexed by time with the force, energies and every probe's stress,
        displacement and velocity (columns named with their units). Needs pandas."""
        import pandas as pd

        cols = {k: getattr(self, k) for k in _SERIES if k not in ("t_s", "probe_depth_m")}
        for i, name in enumerate(self.probe_names):
            cols[f"stress_pa[{name}]"] = self.stress_pa[i]
            cols[f"u_rel_m[{name}]"] = self.u_rel_m[i]
            cols[f"v_rel_m_s[{name}]"] = self.v_rel_m_s[i]
        return pd.DataFrame(cols, index=pd.Index(self.t_s, name="t_s"))

    def __repr__(self):
        return (
            f"Results({self.scenario!r}: {len(self.t_s)} samples, dt = {self.dt_s:g} s, "
            f"{self.elements} elements, probes {self.probe_names})"
        )


def run(scenario, duration=None, dt=None, sample_rate=None):
    """Integrate the scenario file from rest (as `dthsim run SCENARIO --duration D --dt DT`)
    and return its histories as a `Results`. `sample_rate` (Hz) defaults to the scenario's
    `output.sample_rate_hz`, else 10 kHz; the solver also samples at each field-snapshot step,
    exactly like the file `dthsim run` writes."""
    return Results(_native.run(str(scenario), duration, dt, sample_rate))


def load_mcap(path):
    """Every JSON channel of a dthsim MCAP file as `{topic: {field: numpy array}}` (one row per
    message; array fields give 2-D arrays, e.g. `/probes` `stress_pa` is messages x probes), plus
    `"metadata"`: `{record name: {key: value}}`. Non-JSON channels (`/scene`, `/log`, protobuf)
    are counted in `"skipped_non_json"`."""
    raw = _native.load_mcap(str(path))
    out = {}
    for topic, fields in raw["topics"].items():
        t = {}
        for k, values in fields.items():
            try:
                t[k] = np.asarray(values, dtype=float)
            except (TypeError, ValueError):
                t[k] = values  # strings or ragged arrays stay lists
        out[topic] = t
    out["metadata"] = raw["metadata"]
    out["skipped_non_json"] = raw["skipped_non_json"]
    return out
