"""Reads drum's outputs the way users will: pandas for the CSVs, PyPI's mcap
for events.mcap, h5py for checkpoints."""
import json
import tomllib

import h5py
import pandas as pd
import pytest
from mcap.reader import make_reader

# `run_dir` (conftest.py): one small wet drum run per session.


def test_events_mcap_balances_with_summary(run_dir):
    summary = pd.read_csv(run_dir / "summary.csv")
    wet = summary[summary.rotation_since_wetting > 0]
    assert len(wet) >= 1
    n_g0 = int(wet.granule_size.iloc[0] - wet.accretions.iloc[0] + wet.erosions.iloc[0])
    events, rotations = [], []
    with open(run_dir / "events.mcap", "rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        assert header.library == "drum-events/1"
        stats = reader.get_summary().statistics
        assert stats.message_count > 0
        for schema, channel, message in reader.iter_messages():
            assert schema.encoding == "jsonschema" and channel.message_encoding == "json"
            body = json.loads(message.data)
            # log_time is the simulated time in ns (to the nearest ns).
            assert abs(message.log_time - body["time_s"] * 1e9) <= 1
            (events if channel.topic == "/granule/events" else rotations).append((message.log_time, body))
    assert len(events) > 0
    for _, row in wet.iterrows():
        t = round(row.time_s * 1e9) + 1
        acc = sum(1 for lt, e in events if lt <= t and e["kind"] == "accretion")
        ero = sum(1 for lt, e in events if lt <= t and e["kind"] == "erosion")
        assert acc == row.accretions and ero == row.erosions
        assert acc - ero == row.granule_size - n_g0
    assert len(rotations) == len(summary)


def test_events_csv_matches_mcap(run_dir):
    csv = pd.read_csv(run_dir / "events.csv")
    with open(run_dir / "events.mcap", "rb") as f:
        n = sum(1 for _, ch, _ in make_reader(f).iter_messages() if ch.topic == "/granule/events")
    assert n == len(csv)
    assert set(csv.kind) <= {"accretion", "erosion"}


def test_checkpoint_reads_with_h5py(run_dir):
    path = run_dir / "checkpoints" / "rot_0001.h5"
    with h5py.File(path, "r") as f:
        assert f.attrs["kind"] == "drum-checkpoint"
        assert isinstance(f.attrs["state_blake3"], str) and len(f.attrs["state_blake3"]) == 64
        n = int(f.attrs["n_particles"])
        pos = f["particles/position"][()]
        assert pos.shape == (n, 3)
        frame = pd.DataFrame(pos, columns=["x", "y", "z"])
        assert frame.notna().all().all()
        config = tomllib.loads(f.attrs["config_toml"])
        assert config["particles"]["count"] == n
        ids = f["contacts/ids"][()]
        assert (ids[:, 0] < ids[:, 1]).all()
    summary = pd.read_csv(run_dir / "summary.csv")
    with h5py.File(path, "r") as f:
        assert summary.state_blake3.iloc[0] == f.attrs["state_blake3"]


def test_trajectory_reads_as_h5md_with_h5py_and_pandas(run_dir):
    with h5py.File(run_dir / "trajectory.h5", "r") as f:
        assert list(f["h5md"].attrs["version"]) == [1, 1]
        assert f["h5md/creator"].attrs["name"] == "drum"
        pos = f["particles/all/position"]
        value, step, time = pos["value"], pos["step"][()], pos["time"][()]
        assert value.ndim == 3 and value.shape[2] == 3 and value.shape[0] == len(step) == len(time)
        assert (step[1:] > step[:-1]).all()
        assert value.compression == "gzip"
        assert value.attrs["si_unit"] == "m"
        last = pd.DataFrame(value[-1], columns=["x", "y", "z"])
        last["wet"] = f["particles/all/wet/value"][-1]
        last["species"] = f["particles/all/species"][()]
        assert len(last) == f["particles/all/radius"].shape[0]
        assert last.wet.sum() == 90  # 30 seed + 60 free wet particles
    summary = pd.read_csv(run_dir / "summary.csv")
    # The frame at each whole rotation is the state of that summary row.
    assert set(summary.step) <= set(step)
    assert (run_dir / "trajectory.xdmf").read_text().count("<Grid Name=\"frame") == len(step)


def test_trajectory_opens_in_mdanalysis(run_dir):
    mda = pytest.importorskip("MDAnalysis")
    # No chemistry here: an empty topology of N particles, then the H5MD reader.
    with h5py.File(run_dir / "trajectory.h5", "r") as f:
        n = f["particles/all/species"].shape[0]
    u = mda.Universe.empty(n, trajectory=True)
    u.load_new(str(run_dir / "trajectory.h5"), format="H5MD", convert_units=False)
    with h5py.File(run_dir / "trajectory.h5", "r") as f:
        frames, last = f["particles/all/position/value"].shape[0], f["particles/all/position/value"][-1]
    assert u.trajectory.n_frames == frames
    u.trajectory[-1]
    assert abs(u.atoms.positions - last).max() < 1e-6 * abs(last).max()


def test_xdmf_drum_and_particles_reference_the_trajectory(run_dir):
    """Every HDF path the XDMF sidecar names exists, with the dimensions it
    states; the drum's vertices at each frame are one mesh turned by that
    frame's angle about z (what ParaView shows turning with the particles)."""
    import re
    import numpy as np

    xdmf = (run_dir / "trajectory.xdmf").read_text()
    refs = re.findall(r'<DataItem Dimensions="([0-9 ]+)"[^>]*Format="HDF">trajectory\.h5:([^<]+)</DataItem>', xdmf)
    assert refs
    with h5py.File(run_dir / "trajectory.h5", "r") as f:
        for dims, path in refs:
            assert path in f, path
            assert tuple(int(d) for d in dims.split()) == f[path].shape, path
        assert xdmf.count('<Grid Name="drum"') == f["drum/angle/value"].shape[0]
        pos, angle = f["drum/position/value"][()], f["drum/angle/value"][()]
        conn = f["drum/connectivity"][()]
        assert conn.shape == (pos.shape[1] // 3, 3) and conn.max() == pos.shape[1] - 1
        assert (np.diff(angle) > 0).all()
        def to_drum_frame(k):  # turn frame k back by its drum angle about z
            c, s = np.cos(angle[k]), np.sin(angle[k])
            turn = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
            return pos[k] @ turn  # row vectors: v @ R = R^T v = R(-angle) v
        for k in range(len(angle)):
            assert np.allclose(to_drum_frame(k), to_drum_frame(0), rtol=0, atol=1e-12)
