"""Workspace maps against answers known in closed form, the same map from a Dask cluster as
from one process (a worker killed midway included), and memory that does not grow with the
number of samples."""

from __future__ import annotations

import math
import os
import signal
import tracemalloc

import numpy as np
import pytest
from typer.testing import CliRunner

import cad2sim
from cad2sim import workspace
from cad2sim.cli import app
from conftest import EXAMPLES

L1, L2 = 0.300, 0.250  # planar_2r's upper arm and forearm, m


@pytest.fixture
def free_2r(example_copy):
    """planar_2r with both joints turning fully: its tool reaches the annulus L1-L2..L1+L2."""
    model = example_copy("planar_2r")
    model.replace("mechanism.yaml", "limits: [-160, 160]", "limits: [-180, 180]")
    model.replace("mechanism.yaml", "limits: [-150, 150]", "limits: [-180, 180]")
    return cad2sim.load(model.folder)


def test_a_planar_2r_reaches_its_annulus_with_its_closed_form_manipulability(free_2r):
    voxel = 0.02
    result = workspace(free_2r, "F_3_tcp", samples=400_000, voxel=voxel, orientations=8, seed=1)
    assert result.count.sum() == 400_000 and result.settings.rank == 2
    assert result.count.shape[2] == 1  # planar: one layer of voxels
    corner = result.origin[:2] + voxel * np.indices(result.count.shape[:2]).transpose(1, 2, 0)
    # the radii a voxel's square spans: from its nearest to its farthest point to the axis
    nearest = np.linalg.norm(np.clip(0.0, corner, corner + voxel), axis=2)
    farthest = np.max(
        [np.linalg.norm(corner + voxel * np.array(c), axis=2) for c in np.ndindex(2, 2)], axis=0
    )
    reached = result.count[:, :, 0] > 0
    inside = (nearest > L1 - L2 + 1e-9) & (farthest < L1 + L2 - 1e-9)
    outside = (farthest < L1 - L2) | (nearest > L1 + L2)
    assert inside.sum() > 500
    assert reached[inside].all()  # every voxel wholly in the annulus is reached,
    assert not reached[outside].any()  # none wholly out of it

    # manipulability |l1 l2 sin q2| with r² = l1² + l2² + 2 l1 l2 cos q2: the best in a voxel
    # lies between the closed form's values over the radii the voxel spans
    def w(r):
        c = np.clip((r**2 - L1**2 - L2**2) / (2 * L1 * L2), -1, 1)
        return L1 * L2 * np.sqrt(1 - c**2)

    best = result.manipulability[:, :, 0][inside]
    radii = np.linspace(nearest[inside], farthest[inside], 50)
    peak_radius = math.hypot(L1, L2)  # where w peaks at l1 l2
    spans_peak = (nearest[inside] <= peak_radius) & (peak_radius <= farthest[inside])
    upper = np.where(spans_peak, L1 * L2, w(radii).max(axis=0))
    assert (best <= upper + 1e-12).all()
    assert (best >= w(radii).min(axis=0) - 1e-12).all()
    peak = result.manipulability[np.isfinite(result.manipulability)].max()
    assert peak == pytest.approx(L1 * L2, rel=1e-3)  # at q2 = ±90°


def test_the_scara_reaches_a_cylinder_shell():
    mech = cad2sim.load(EXAMPLES / "scara")
    result = workspace(mech, "F_5_tool", samples=300_000, voxel=0.025, orientations=16)
    centres, _ = result.centers()
    r = np.linalg.norm(centres[:, :2], axis=1)
    half = 0.025 * math.sqrt(2) / 2
    assert r.max() <= 0.325 + 0.225 + half
    stroke = centres[:, 2].max() - centres[:, 2].min()
    assert stroke == pytest.approx(0.200, abs=0.025 + 1e-9)  # the quill's 200 mm


def test_constraint_singularities_of_the_3rrr_are_its_concurrent_distal_legs():
    """Gosselin–Angeles type II: the platform gains a freedom where the lines of the three
    distal links meet in one point.  The samples flagged near a constraint singularity are
    those, by the legs' own geometry from FK."""
    mech = cad2sim.load(EXAMPLES / "platform_3rrr")
    result = workspace(mech, "F_8_center", samples=30_000, voxel=0.01, threshold=2e-2, seed=3)
    assert result.unassembled > 0 and len(result.unassembled_examples) > 0
    with pytest.raises(cad2sim.AssemblyError):
        mech.solve(result.unassembled_examples[:1])
    flagged = result.singular_examples
    assert len(flagged) >= 5

    def concurrency(Q):
        poses = mech.fk(Q)
        lines = []
        for elbow, tip in (("F_2_5_5", "F_5_8_5"), ("F_3_6_6", "F_6_8_6"), ("F_4_7_7", "F_7_8_7")):
            p, q = poses[elbow][:, :2, 3], poses[tip][:, :2, 3]
            d = (q - p) / np.linalg.norm(q - p, axis=1, keepdims=True)
            normal = np.stack([-d[:, 1], d[:, 0]], axis=1)
            lines.append(np.column_stack([normal, -(normal * p).sum(axis=1)]))
        return np.abs(np.linalg.det(np.stack(lines, axis=1)))  # 0: concurrent (or parallel)

    ordinary = mech.sample(300, np.random.default_rng(0))
    assert np.median(concurrency(flagged)) < 0.05 * np.median(concurrency(ordinary))


def test_a_local_dask_cluster_gives_the_same_maps_even_when_a_worker_is_killed(tmp_path):
    pytest.importorskip("distributed")
    from distributed import Client, LocalCluster

    mech = cad2sim.load(EXAMPLES / "arm_7dof")
    settings = dict(samples=120_000, voxel=0.05, orientations=32, seed=7, chunk=8192)
    here = workspace(mech, "F_8_tcp", **settings)
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        plain = workspace(mech, "F_8_tcp", **settings, scheduler=cluster.scheduler_address)
        with Client(cluster) as client:
            pids = list(client.run(os.getpid).values())
        killed = []

        def kill_one(done, total):
            if not killed and done >= 3 * 8192:
                os.kill(pids[0], signal.SIGKILL)  # the nanny restarts it; its chunks run again
                killed.append(pids[0])

        survived = workspace(
            mech, "F_8_tcp", **settings, scheduler=cluster.scheduler_address, progress=kill_one
        )
    assert killed
    for other in (plain, survived):
        for name in ("count", "directions", "manipulability", "inverse_condition", "origin"):
            np.testing.assert_array_equal(getattr(other, name), getattr(here, name), err_msg=name)


def test_a_local_cluster_speaks_tls_and_turns_strangers_away():
    """--workers: the cluster's traffic is TLS with credentials made for the run, so another
    local user can neither send it work nor read it; the maps are the same as here."""
    pytest.importorskip("distributed")
    from distributed import Client, default_client

    mech = cad2sim.load(EXAMPLES / "arm_7dof")
    settings = dict(samples=40_000, voxel=0.05, orientations=8, seed=3, chunk=8192)
    seen: list[str] = []

    def probe(done, total):
        if seen:
            return
        address = default_client().scheduler.address
        seen.append(address)
        for stranger in (address, address.replace("tls://", "tcp://")):  # no credentials
            with pytest.raises((OSError, TimeoutError, TypeError)):  # TLS needs a context
                Client(stranger, timeout="3s")

    on_cluster = workspace(mech, "F_8_tcp", **settings, workers=2, progress=probe)
    assert seen and seen[0].startswith("tls://127.0.0.1:"), seen
    here = workspace(mech, "F_8_tcp", **settings)
    np.testing.assert_array_equal(on_cluster.count, here.count)


def test_a_scheduler_that_accepts_and_never_answers_is_given_up_on():
    """A port that takes the connection and says nothing: a located error after the connect
    budget (the handshake included), not a wait for ever."""
    import socket

    pytest.importorskip("distributed")
    mech = cad2sim.load(EXAMPLES / "planar_2r")
    with socket.socket() as silent:
        silent.bind(("127.0.0.1", 0))
        silent.listen(8)
        address = f"tcp://127.0.0.1:{silent.getsockname()[1]}"
        with pytest.raises(cad2sim.Cad2SimError, match="cannot use the Dask scheduler"):
            workspace(mech, "F_3_tcp", samples=1000, voxel=0.05, scheduler=address)


def test_memory_stays_bounded_by_the_grid_not_the_samples():
    mech = cad2sim.load(EXAMPLES / "planar_2r")
    peaks = []
    for samples in (40_000, 400_000):
        tracemalloc.start()
        workspace(mech, "F_3_tcp", samples=samples, voxel=0.02, orientations=8, chunk=8192)
        peaks.append(tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
    assert peaks[1] < 1.5 * peaks[0], peaks


def test_the_command_writes_the_maps_pictures_and_says_what_it_found(tmp_path):
    out = tmp_path / "ws"
    result = CliRunner().invoke(
        app,
        [
            "workspace",
            str(EXAMPLES / "fourbar"),
            "--frame",
            "F_3_4_4",
            "--samples",
            "2e4",
            "--voxel",
            "5",
            "-o",
            str(out),
        ],
    )
    assert result.exit_code == 0, result.output
    assert "fourbar: 20,000 samples of F_3_4_4" in result.output
    assert "loops: 0 samples cannot be assembled" in result.output
    data = np.load(out / "workspace.npz")
    assert int(data["count"].sum()) == 20_000 and float(data["voxel"]) == pytest.approx(0.005)
    for picture in ("projections.png", "points.png"):
        assert (out / picture).stat().st_size > 10_000
    bad = CliRunner().invoke(app, ["workspace", str(EXAMPLES / "fourbar"), "--frame", "F_nope"])
    assert bad.exit_code == 1 and "unknown frame 'F_nope'" in bad.output
