"""The browser viewer, server side: its scene follows mech.fk, bad inputs leave the last pose."""

from __future__ import annotations

import math
import socket

import numpy as np
import pytest

import cad2sim
from cad2sim.ground.transforms import quat_to_matrix
from cad2sim.model.graph import body_pose, entering_frame
from conftest import EXAMPLE_NAMES, EXAMPLES
from test_loops import planar_fourbar

pytest.importorskip("viser", reason="the viewer needs viser (pip install 'cad2sim[view]')")


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


@pytest.fixture
def viewer_of():
    viewers = []

    def make(mech):
        from cad2sim.view import Viewer

        viewer = Viewer(mech, port=free_port())
        viewers.append(viewer)
        return viewer

    yield make
    for viewer in viewers:
        viewer.close()


def node_pose(node) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = quat_to_matrix(np.asarray(node.wxyz, float))
    T[:3, 3] = node.position
    return T


@pytest.mark.parametrize("example", EXAMPLE_NAMES)
def test_every_link_node_sits_where_fk_puts_its_body_frame(example, viewer_of, rng):
    mech = cad2sim.load(EXAMPLES / example, trust=True)
    viewer = viewer_of(mech)
    for q in mech.sample(3, rng):
        assert viewer.set_q(q)
        for index, link in viewer.links.items():
            frame = entering_frame(mech.model, index)
            expected = mech.fk(q)[frame] if frame else body_pose(mech.model, index)
            np.testing.assert_allclose(node_pose(link.node), expected, atol=1e-9)
        # the sliders show q in the model's units
        units = mech.model.units
        shown = [
            s.value * units.factor(v.quantity)
            for s, v in zip(viewer.sliders, mech.model.coordinates, strict=True)
        ]
        np.testing.assert_allclose(shown, q, atol=1e-9)
    assert viewer.last_update < 1.0  # seconds on the server for one change


def test_an_input_that_cannot_be_assembled_shows_a_banner_and_keeps_the_last_pose(viewer_of):
    mech = planar_fourbar(0.28, 0.35, 0.3, 0.4, math.radians(60))  # cannot point away (120 deg)
    viewer = viewer_of(mech)
    assert viewer.set_q([0.2])
    before = {i: node_pose(link.node) for i, link in viewer.links.items()}
    assert not viewer.set_q([math.radians(120)])
    assert "Cannot be assembled" in viewer.banner.content
    for i, link in viewer.links.items():
        np.testing.assert_allclose(node_pose(link.node), before[i])
    assert viewer.set_q([0.0]) and viewer.banner.content == ""


def test_clicking_a_frame_shows_its_pose_in_model_units(viewer_of):
    mech = cad2sim.load(EXAMPLES / "planar_2r")
    viewer = viewer_of(mech)
    viewer.set_q(np.radians([90.0, 0.0]))
    viewer._clicked("F_3_tcp", None)  # what a click on its triad calls
    T = mech.fk(np.radians([90.0, 0.0]))["F_3_tcp"]
    x, y, z = T[:3, 3] * 1000
    assert f"**F_3_tcp** at ({x:.6g}, {y:.6g}, {z:.6g}) mm" in viewer.picked.content


def test_the_viewer_from_python_is_a_handle_that_moves_and_closes():
    mech = cad2sim.load(EXAMPLES / "planar_2r")
    viewer = cad2sim.Viewer(mech, port=free_port())
    try:
        assert viewer.url.startswith("http://127.0.0.1:")
        assert viewer.set_q([0.3, -0.4])
        np.testing.assert_allclose(viewer.q, [0.3, -0.4])
    finally:
        viewer.close()


def _browser():
    """Headless Chromium through selenium, or why there is none."""
    import shutil

    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.options import Options
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        pytest.skip("selenium is not installed (pip install selenium)")
    driver = shutil.which("chromedriver")
    if shutil.which("chromium") is None or driver is None:
        pytest.skip("no Chromium (Debian: apt-get install chromium chromium-driver; CI has it)")
    options = Options()
    for argument in (
        "--headless=new",
        "--no-sandbox",
        "--disable-dev-shm-usage",
        "--window-size=1200,800",
        "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader",
    ):
        options.add_argument(argument)
    return webdriver.Chrome(service=Service(driver), options=options)


def _scene_pixels(path) -> np.ndarray:
    """The screenshot's 3-D view (left of the control panel, below the notifications)."""
    from PIL import Image

    return np.asarray(Image.open(path).convert("RGB"), dtype=int)[150:620, 330:850]


def test_a_real_browser_draws_the_mechanism_and_a_slider_moves_it(viewer_of, tmp_path):
    import os
    import time
    from pathlib import Path

    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    browser = _browser()
    folder = Path(os.environ.get("CAD2SIM_ARTIFACTS", tmp_path))
    folder.mkdir(parents=True, exist_ok=True)
    viewer = viewer_of(cad2sim.load(EXAMPLES / "arm_7dof"))
    try:
        browser.get(viewer.url)
        deadline = time.time() + 60
        while time.time() < deadline and not browser.find_elements(
            By.CSS_SELECTOR, "[role=slider]"
        ):
            time.sleep(0.5)
        time.sleep(4)  # the meshes arrive after the page
        before, after = folder / "viewer-zero.png", folder / "viewer-moved.png"
        browser.save_screenshot(str(before))
        slider = browser.find_elements(By.CSS_SELECTOR, "[role=slider]")[0]
        ActionChains(browser).click_and_hold(slider).move_by_offset(30, 0).release().perform()
        deadline = time.time() + 20
        while time.time() < deadline and viewer.q[0] == 0.0:
            time.sleep(0.2)
        time.sleep(3)
        browser.save_screenshot(str(after))
    finally:
        browser.quit()
    print(f"screenshots: {before} {after}")
    assert viewer.q[0] > 0.1  # the page's slider moved the mechanism on the server
    first, second = _scene_pixels(before), _scene_pixels(after)
    assert (np.abs(first - 255).sum(axis=2) > 60).sum() > 2000  # not blank: the arm is there
    assert (np.abs(first - second).sum(axis=2) > 60).sum() > 500  # and it moved


def test_a_model_that_does_not_load_shows_its_problems_and_its_bad_frame_pair(example_copy):
    from cad2sim.view import ProblemView

    model = example_copy("planar_2r")
    model.replace("frames.csv", "F_2_3_3,300.000000", "F_2_3_3,302.500000")  # 2.5 mm off
    with pytest.raises(cad2sim.ModelError) as error:
        cad2sim.load(model.folder)
    view = ProblemView(model.folder, error.value, port=free_port())
    try:
        assert "does not load" in view.banner.content
        assert "origins of F_2_3_2 and F_2_3_3 are 2.5 mm apart" in view.banner.content
        assert view.bad_pairs == ["2-3"]
    finally:
        view.close()


def test_the_viewer_reloads_a_changed_model_and_keeps_q(example_copy, viewer_of):
    import time

    model = example_copy("planar_2r")
    viewer = viewer_of(cad2sim.load(model.folder))
    viewer.watch(model.folder, interval=0.1)
    assert viewer.set_q([0.4, -0.3])
    first = viewer.mech
    # the elbow moved 20 mm outwards in CAD (both of its frames), exported again
    text = model.text("frames.csv").replace("300.000000,0.000000,80", "320.000000,0.000000,80")
    model.write("frames.csv", text)
    deadline = time.time() + 60
    while viewer.mech is first and time.time() < deadline:
        time.sleep(0.1)
    assert viewer.mech is not first, viewer.banner.content
    np.testing.assert_allclose(viewer.q, [0.4, -0.3])
    fore = next(i for i, link in viewer.links.items() if link.name == "fore")
    expected = viewer.mech.fk([0.4, -0.3])[entering_frame(viewer.mech.model, fore)]
    np.testing.assert_allclose(node_pose(viewer.links[fore].node), expected, atol=1e-9)
    moved = expected[:3, 3] - first.fk([0.4, -0.3])["F_2_3_3"][:3, 3]
    assert np.linalg.norm(moved) == pytest.approx(0.020, abs=1e-9)  # the elbow, 20 mm out


def test_a_path_plays_and_the_record_button_writes_what_read_path_reads(viewer_of, tmp_path, rng):
    from cad2sim.io.path_csv import read_path

    mech = cad2sim.load(EXAMPLES / "scara")
    viewer = viewer_of(mech)
    Q = mech.sample(4, rng)
    poses = tmp_path / "poses.csv"
    viewer.play(Q, record=poses)
    for k in (2, 0, 3):
        viewer._step.value = k  # what the time slider does
        np.testing.assert_allclose(viewer.q, Q[k], atol=1e-12)
        viewer.record(poses)
    text = poses.read_text().splitlines()
    assert text[0] == ",".join(mech.coordinates) and len(text) == 4
    np.testing.assert_allclose(read_path(poses, mech.model).q, Q[[2, 0, 3]], atol=1e-9)
    poses.write_text("q_1_2,q_2_3\n1,2\n")
    with pytest.raises(cad2sim.InputError, match="the header lacks the coordinates of q_3_4"):
        read_path(poses, mech.model)


def test_a_broken_model_becomes_the_live_viewer_once_fixed(example_copy):
    """The problem page draws the meshes it can read, follows the folder, and turns into the
    viewer (sliders, link nodes where fk puts them) when the frames are exported right again."""
    import time

    from cad2sim.view import ProblemView

    model = example_copy("scara")
    good = model.text("frames.csv")
    model.replace("frames.csv", "F_2_3_3,", "F_2_3_3_typo,")
    with pytest.raises(cad2sim.ModelError) as error:
        cad2sim.load(model.folder)
    view = ProblemView(model.folder, error.value, port=free_port())
    try:
        assert sorted(view.meshes) == sorted(cad2sim.load(EXAMPLES / "scara").model.meshes)
        view.watch(model.folder, interval=0.1)
        model.write("frames.csv", good)
        deadline = time.time() + 60
        while view.viewer is None and time.time() < deadline:
            time.sleep(0.1)
        assert view.viewer is not None, view.banner.content
        mech = view.viewer.mech
        assert view.viewer.set_q(np.array([0.3, -0.2, 0.05, 0.1]))
        for index, link in view.viewer.links.items():
            frame = entering_frame(mech.model, index)
            q = [0.3, -0.2, 0.05, 0.1]
            expected = mech.fk(q)[frame] if frame else body_pose(mech.model, index)
            np.testing.assert_allclose(node_pose(link.node), expected, atol=1e-9)
    finally:
        view.close()


def test_the_problem_page_of_a_cad_model_draws_its_cad_frames_and_shapes(example_copy):
    """The V4 engine with one frame mapped to an LCS that does not exist: the page still draws
    every other CAD frame and the links' shapes from the CAD."""
    from cad2sim.io.freecad.shapes import ocp_available
    from cad2sim.view import ProblemView

    if not ocp_available():
        pytest.skip("OpenCASCADE (cad2sim[cad]) missing")
    model = example_copy("v4_engine")
    model.replace("mechanism.yaml", '"Piston_1#LCS_0"', '"Piston_1#LCS_nowhere"')
    with pytest.raises(cad2sim.ModelError) as error:
        cad2sim.load(model.folder)
    view = ProblemView(model.folder, error.value, port=free_port())
    try:
        assert "LCS_nowhere" in view.banner.content
        shipped = cad2sim.load(EXAMPLES / "v4_engine").model
        assert sorted(view.meshes) == sorted(shipped.meshes)
    finally:
        view.close()


def scene_messages(url: str, origin: str | None) -> int | str:
    """How many messages a websocket to ``url`` opened from ``origin`` receives, or why it was
    closed."""
    import asyncio

    import viser
    from websockets.asyncio.client import connect
    from websockets.exceptions import ConnectionClosed

    async def attempt() -> int | str:
        count = 0
        async with connect(url, origin=origin, subprotocols=[f"viser-v{viser.__version__}"]) as ws:
            try:
                while True:
                    await asyncio.wait_for(ws.recv(), 2)
                    count += 1
            except TimeoutError:
                return count
            except ConnectionClosed as closed:
                return f"closed {closed.rcvd.code if closed.rcvd else None} after {count}"

    return asyncio.run(attempt())


def test_the_scene_goes_only_to_the_printed_page(viewer_of):
    """The page's own websocket gets the scene; one from another site (any page the user has
    open), or without the token in the printed URL, is closed before a message is sent."""
    viewer = viewer_of(cad2sim.load(EXAMPLES / "planar_2r"))
    websocket = viewer.url.partition("?websocket=")[2]
    address = websocket.removeprefix("ws://").partition("/")[0]
    assert isinstance(scene_messages(websocket, f"http://{address}"), int)
    assert scene_messages(websocket, f"http://{address}") > 0
    assert scene_messages(websocket, "http://evil.example") == "closed 1008 after 0"
    assert scene_messages(websocket, f"http://evil.example:{address.split(':')[1]}") == (
        "closed 1008 after 0"
    )  # DNS rebinding: the attacker's name, this address
    assert scene_messages(f"ws://{address}/", f"http://{address}") == "closed 1008 after 0"
    assert scene_messages(f"ws://{address}/wrong", None) == "closed 1008 after 0"


def test_the_access_rule():
    from cad2sim.serving import allowed

    token = "abc"
    assert allowed("/abc", "http://127.0.0.1:8080", "127.0.0.1:8080", token)
    assert allowed("/abc", None, "127.0.0.1:8080", token)  # not a browser: the token suffices
    assert not allowed("/abc", "http://evil.example", "127.0.0.1:8080", token)
    assert not allowed("/abc", "null", "127.0.0.1:8080", token)  # a sandboxed frame
    assert not allowed("/abd", "http://127.0.0.1:8080", "127.0.0.1:8080", token)
    assert not allowed("/", None, "127.0.0.1:8080", token)
    assert not allowed("/\u00e9", None, "127.0.0.1:8080", token)  # no TypeError on non-ASCII


def test_serving_on_every_network_warns(monkeypatch):
    from cad2sim.serving import ExposedWarning, serve

    with pytest.warns(ExposedWarning, match="every machine that can reach this one"):
        server, url = serve("0.0.0.0", free_port())
    server.stop()
    assert "?websocket=ws://0.0.0.0:" in url


def test_the_model_is_never_shared_through_visers_public_tunnel(viewer_of):
    """viser can open a public URL on its relay at a click; the viewer hides the button and
    ignores the request (a page could send it anyway)."""
    viewer = viewer_of(cad2sim.load(EXAMPLES / "planar_2r"))
    assert "request_share_url" in vars(viewer.server)  # the server's own is shadowed
    assert viewer.server.request_share_url() is None
