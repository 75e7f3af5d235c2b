"""Exports (export.py, export_mcap.py): MCAP read back with the mcap reader, and round trips
of Parquet, NetCDF and .mat equal to the trajectory (names, shapes, units)."""

import csv
import json

import numpy as np
import pytest

import cooplift as cl
from cooplift import signals as registry
from cooplift.export import FORMATS, dims, to_pandas

from _support import cooplift

T_FINAL = 1.0


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A short run of three agents carrying a rigid payload (5.5.3-a), as `cooplift run`
    writes it."""
    out = tmp_path_factory.mktemp("run")
    sc = cl.variant(cl.load_scenario("thesis/5.5.3-a"), {"simulation.t_final": T_FINAL})
    cl.simulate(sc).save(out / "trajectory.npz")
    return out


@pytest.fixture(scope="module")
def traj(run_dir):
    return cl.Trajectory.load(run_dir / "trajectory.npz")


def test_mcap_read_back_has_the_topics_counts_schemas_and_values(run_dir, traj):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    r = cooplift("export", run_dir, "--format", "mcap")
    assert r.returncode == 0, r.stderr
    path = run_dir / "trajectory.mcap"
    assert str(path) in r.stdout
    K = traj.t.size
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        counts = summary.statistics.channel_message_counts
        topics = {c.topic: (summary.schemas[c.schema_id].name, counts[c.id])
                  for c in summary.channels.values()}
        assert topics["/payload/pose"] == ("geometry_msgs/msg/PoseStamped", K)
        assert topics["/tf"] == ("tf2_msgs/msg/TFMessage", K)
        for i in (1, 2, 3):
            assert topics[f"/agent_{i}/pose"] == ("geometry_msgs/msg/PoseStamped", K)
            assert topics[f"/agent_{i}/contact_force"] == ("geometry_msgs/msg/WrenchStamped", K)
            assert topics[f"/agent_{i}/thrust"] == ("geometry_msgs/msg/WrenchStamped", K)
            assert topics[f"/agent_{i}/signals/thrust"] == ("std_msgs/msg/Float64", K)
        k = K // 2   # the values at t = 0.5 s
        ns = round(traj.t[k] * 1e9)
        seen = {}
        for _, channel, message, msg in reader.iter_decoded_messages(
                topics=["/payload/pose", "/agent_2/contact_force", "/agent_2/pose", "/tf"]):
            if message.log_time == ns:
                seen[channel.topic] = msg
    pose = seen["/payload/pose"].pose
    assert seen["/payload/pose"].header.stamp.sec * 10**9 + seen["/payload/pose"].header.stamp.nanosec == ns
    assert [pose.position.x, pose.position.y, pose.position.z] == pytest.approx(traj["x_c"][k])
    q0, *qv = traj["q_c"][k]   # [q0, qv] -> ROS (x, y, z, w), up to the sign
    q = np.array([pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w])
    assert abs(q @ np.array([*qv, q0])) == pytest.approx(1.0)
    force = seen["/agent_2/contact_force"].wrench.force
    assert [force.x, force.y, force.z] == pytest.approx(traj["f"][k, 1])
    o = seen["/agent_2/pose"].pose.orientation
    from scipy.spatial.transform import Rotation
    assert Rotation.from_quat([o.x, o.y, o.z, o.w]).as_matrix() == pytest.approx(traj["R"][k, 1])
    frames = {t.child_frame_id: t for t in seen["/tf"].transforms}
    assert set(frames) == {"payload", "agent_1", "agent_2", "agent_3"}
    assert frames["agent_3"].header.frame_id == "world"
    assert frames["agent_3"].transform.translation.z == pytest.approx(traj["x"][k, 2, 2])


def test_parquet_round_trip(tmp_path, traj):
    import pandas as pd
    import pyarrow.parquet as pq

    path = traj.export(tmp_path / "t.parquet")
    df = pd.read_parquet(path)
    assert df.shape[0] == traj.t.size and (df["t"].to_numpy() == traj.t).all()
    assert (df["f[2].y"].to_numpy() == traj["f"][:, 1, 1]).all()
    assert (df["x_c.z"].to_numpy() == traj["x_c"][:, 2]).all()
    assert (df["R[3].1.x"].to_numpy() == traj["R"][:, 2, 1, 0]).all()
    assert (df["thrust[1]"].to_numpy() == traj["thrust"][:, 0]).all()
    n_columns = 1 + sum(a[0].size for a in traj.signals.values())
    assert df.shape[1] == n_columns
    assert df.attrs["units"]["f[2].y"] == "N" and df.attrs["units"]["V"] == "J"
    field = pq.read_schema(path).field("Omega_c.z")
    assert field.metadata[b"unit"] == b"rad/s"


def test_long_form_has_one_row_per_time_and_component(traj):
    df = to_pandas(traj, "long")
    assert len(df) == traj.t.size * sum(a[0].size for a in traj.signals.values())
    rows = df[(df.signal == "f") & (df.agent == 3) & (df.component == "z")]
    assert (rows["value"].to_numpy() == traj["f"][:, 2, 2]).all()
    assert set(rows["unit"]) == {"N"}
    team = df[(df.signal == "x_c") & (df.component == "y")]
    assert team["agent"].isna().all() and (team["value"].to_numpy() == traj["x_c"][:, 1]).all()


def test_netcdf_round_trip(tmp_path, traj):
    import xarray as xr

    path = traj.export(tmp_path / "t.nc")
    with xr.open_dataset(path) as ds:
        assert (ds["time"].to_numpy() == traj.t).all() and ds["time"].attrs["units"] == "s"
        assert list(ds["agent"].to_numpy()) == [1, 2, 3]
        assert list(ds["axis"].to_numpy()) == ["x", "y", "z"]
        for name, arr in traj.signals.items():
            var = ds[name]
            assert var.dims == dims(traj, name) and var.shape == arr.shape, name
            assert var.attrs["units"] == registry.info(name).unit, name
            np.testing.assert_array_equal(var.to_numpy(), arr, err_msg=name)
        assert ds["f"].dims == ("time", "agent", "axis")
        np.testing.assert_array_equal(ds["states"].to_numpy(), traj.states)
        assert json.loads(ds.attrs["scenario"])["name"] == "thesis/5.5.3-a"
        assert json.loads(ds.attrs["scenario"])["simulation"]["t_final"] == T_FINAL


def test_mat_round_trip(tmp_path, traj):
    from scipy.io import loadmat

    path = traj.export(tmp_path / "t.mat")
    mat = loadmat(path, simplify_cells=True)
    np.testing.assert_array_equal(mat["t"], traj.t)
    for name, arr in traj.signals.items():
        s = mat[name]
        assert s["unit"] == registry.info(name).unit, name
        assert s["dims"] == " x ".join(dims(traj, name))
        np.testing.assert_array_equal(s["value"], arr, err_msg=name)
    assert json.loads(mat["meta"]["scenario"])["name"] == "thesis/5.5.3-a"


def test_csv_export_has_a_column_per_component(run_dir, traj):
    r = cooplift("export", run_dir, "--format", "csv", "--out", run_dir / "x.csv")
    assert r.returncode == 0, r.stderr
    with open(run_dir / "x.csv", newline="") as fh:
        header = next(csv.reader(fh))
    assert header[0] == "t" and len(header) == 1 + sum(a[0].size for a in traj.signals.values())


def test_bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path, run_dir):
    before = sorted(p.name for p in run_dir.iterdir())
    for args, message in (([run_dir, "--format", "hdf9"], "--format: unknown format 'hdf9'"),
                          ([tmp_path, "--format", "mat"], "no trajectory.npz")):
        r = cooplift("export", *args)
        assert r.returncode == 2 and message in r.stderr, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1
    assert sorted(p.name for p in run_dir.iterdir()) == before and not list(tmp_path.iterdir())
    assert set(FORMATS) == {"mcap", "parquet", "netcdf", "mat", "csv"}
