"""The MuJoCo peg cell's real behaviour: clearance, entry and block, grasp by friction, slip, F/T gravity.

Every figure comes from the engine (mujoco_world / mujoco_scene); the tool is driven along
straight lines at 4 ms control samples as the robot would.
"""
import math

import numpy as np
import pytest

pytest.importorskip("mujoco")

from etasl_ros_control.devices.mujoco_scene import MujocoScene  # noqa: E402
from etasl_ros_control.devices.mujoco_world import (FT_TO_TIP_M, GRIP_FORCE_N, PhysicsParams,  # noqa: E402
                                                    diametral_free_play)
from etasl_ros_control.devices.peg_geometry import PEG_SETS, load_layout, make_transform  # noqa: E402

R_Z90 = make_transform((0, 0, 0), (0, 0, math.pi / 2))   # fingers close across the rack / bar line
T_TIP_FT = make_transform((0, 0, -FT_TO_TIP_M))


class Driver:
    """Moves the tool (peg_tip pose) of a MujocoScene along straight lines, 4 ms per sample."""

    def __init__(self, scene: MujocoScene, T_tip: np.ndarray):
        self.scene, self.T = scene, T_tip.copy()
        scene.update(self.T, self.T @ T_TIP_FT, False)

    def move(self, T_to: np.ndarray, secs: float, closed: bool) -> None:
        n = max(1, int(secs / 0.004))
        T0 = self.T.copy()
        for k in range(1, n + 1):
            T = T_to.copy()
            T[:3, 3] = T0[:3, 3] + k / n * (T_to[:3, 3] - T0[:3, 3])
            self.scene.update(T, T @ T_TIP_FT, closed)
        self.T = T_to.copy()

    def hold(self, secs: float, closed: bool) -> None:
        self.move(self.T, secs, closed)


def shifted(T: np.ndarray, along_z: float = 0.0, along_x: float = 0.0) -> np.ndarray:
    out = T.copy()
    out[:3, 3] += along_z * T[:3, 2] + along_x * T[:3, 0]
    return out


def pick_peg_1(peg_set: str, params: PhysicsParams = PhysicsParams()):
    layout = load_layout(None, {"peg_set": peg_set})
    scene = MujocoScene(layout, noise=False, params=params)
    T_grasp = layout.T_base_peg_in_slot(0) @ R_Z90
    drv = Driver(scene, shifted(T_grasp, -0.05))
    drv.move(T_grasp, 0.4, False)
    drv.hold(0.57, True)                                  # the 2F-85's full-stroke time
    drv.move(shifted(T_grasp, -0.05), 0.5, True)
    return layout, scene, drv


def insert_at(peg_set: str, offset_m: float):
    """Pick peg 1, line it up ``offset_m`` beside hole 1's axis, push 20 mm down, open: (scene, peg state)."""
    layout, scene, drv = pick_peg_1(peg_set)
    T_h = layout.T_base_holes[0] @ R_Z90
    above = shifted(T_h, -0.005, offset_m)
    drv.move(above, 0.8, True)
    drv.move(shifted(above, 0.020), 0.4, True)
    drv.hold(0.57, False)
    return scene, scene.state()["pegs"]["peg_1"]


@pytest.mark.parametrize("peg_set", PEG_SETS)
def test_free_play_matches_the_drawn_clearance(peg_set):
    layout = load_layout(None, {"peg_set": peg_set})
    rng = np.random.default_rng(7)
    d_hole = float(layout.bands["hole"].draw(rng, 1)[0])
    d_peg = float(layout.bands[peg_set].draw(rng, 1)[0])
    play, penetration = diametral_free_play(layout, d_hole, d_peg, PhysicsParams())
    nominal = d_hole - d_peg
    assert abs(play - nominal) <= max(0.10 * nominal, 2e-6), (play, nominal)
    assert penetration < 1e-6


@pytest.mark.parametrize("peg_set", PEG_SETS)
def test_aligned_peg_enters_its_hole(peg_set):
    scene, st = insert_at(peg_set, 0.0)
    ins = scene.layout.insertion
    assert st["state"] == "inserted" and st["hole"] == "hole_1"
    assert abs(st["depth_m"] - ins.depth_target) <= ins.depth_tolerance
    assert st["lateral_error_at_entry_m"] < 0.1e-3 and st["passed"]


def test_offset_beyond_chamfers_and_clearance_is_stopped_on_the_bar():
    layout = load_layout(None, {"peg_set": "h6"})
    c = 0.5 * 20.052e-3 - 0.5 * 19.987e-3           # the widest radial clearance the bands allow
    offset = c + 2 * layout.insertion.chamfer + 0.2e-3
    scene, st = insert_at("h6", offset)
    assert st["state"] != "inserted" and not st["passed"]
    assert st["collisions"] >= 1
    assert st["depth_m"] is None or st["depth_m"] < layout.insertion.chamfer


def test_fingers_hold_by_friction_and_the_fts_reads_the_pegs_weight():
    layout, scene, drv = pick_peg_1("h6")
    peg = scene.pegs[0]
    assert scene.attached is peg
    rise = float(np.dot(layout.T_base_peg_in_slot(0)[:3, 3] - peg.T_base[:3, 3], layout.T_base_slots[0][:3, 2]))
    assert rise > 0.048                                   # lifted with the tool (0.05 m)
    m_g = float(scene.world.model.body_mass[scene.world.peg_body[0]]) * 9.81
    drv.hold(0.2, True)
    f = scene.wrench_ft
    assert f[2] == pytest.approx(m_g, rel=0.02)           # tool z points down: the weight is +z
    assert np.linalg.norm(f[:2]) < 0.05 * m_g


def test_empty_gripper_reads_no_load():
    layout = load_layout(None, {"peg_set": "h6"})
    scene = MujocoScene(layout, noise=False)
    drv = Driver(scene, shifted(layout.T_base_peg_in_slot(0) @ R_Z90, -0.05))
    drv.hold(0.57, True)
    assert scene.attached is None
    assert np.linalg.norm(scene.wrench_ft[:3]) < 0.05


def _pull(scene, force_n: float, secs: float = 0.15) -> list[float]:
    """Pull the held peg along its axis (out of the fingers) with ``force_n`` [N] for 2 x ``secs``;
    its displacement in the tool [m] after ``secs`` and after 2 ``secs``."""
    w = scene.world
    b = w.peg_body[0]
    before = scene._axial_in_tool(scene.pegs[0])
    z = w.peg_pose(0)[:3, 2]
    out = []
    for _ in range(2):
        for _ in range(int(secs / scene.params.timestep)):
            w.data.xfrc_applied[b, :3] = force_n * z
            w.set_grip(True)
            w.step()
        scene.pegs[0].T_base = w.peg_pose(0)
        out.append(scene._axial_in_tool(scene.pegs[0]) - before)
    w.data.xfrc_applied[b, :3] = 0.0
    return out


def test_a_pull_beyond_friction_slips_the_peg_out_of_flat_pads():
    flat = PhysicsParams(fingertip="flat")
    capacity = 2 * flat.friction_pad * GRIP_FORCE_N      # two fingers, Coulomb
    _, scene, _ = pick_peg_1("h6", flat)
    first, second = _pull(scene, 0.5 * capacity)
    assert first < 0.5e-3 and abs(second - first) < 5e-6   # pad shear only, no creep: held
    _, scene, _ = pick_peg_1("h6", flat)
    first, second = _pull(scene, 1.2 * capacity)
    assert second > 10e-3                                 # slid out of the fingers


def test_the_v_groove_holds_beyond_the_flat_pads_capacity():
    """mu 1.0 on 45 deg flanks: the closing force lies inside the flanks' friction cone (tan 45 = mu), the
    groove wedges the peg in (self-locking): a pull 1.2 x the flat pads' 2 mu F does not move it."""
    p = PhysicsParams()
    assert p.fingertip == "vgroove"
    _, scene, _ = pick_peg_1("h6", p)
    first, second = _pull(scene, 1.2 * 2 * p.friction_pad * GRIP_FORCE_N)
    assert abs(first) < 0.5e-3 and abs(second - first) < 5e-6


def test_scene_plant_runs_the_engine_against_wall_time():
    import json
    import time

    from etasl_ros_control.devices.scene_plant import ScenePlant
    from etasl_ros_control.devices.scene_sim import ARM_JOINTS, ToolKinematics
    from etasl_ros_control.kr6 import KR6_HOME_RAD

    layout = load_layout(None, {"peg_set": "h6"})
    plant = ScenePlant(layout, ToolKinematics(), seed=1, noise=False, physics="mujoco")
    try:
        t_end = time.monotonic() + 0.5
        while time.monotonic() < t_end:
            plant.on_joints(list(ARM_JOINTS), list(KR6_HOME_RAD), time.monotonic())
            time.sleep(0.004)
        out = plant.step(time.monotonic())
        state = json.loads(out.state_json)
        assert state["world"] == "mujoco" and state["engine_version"]
        assert state["physics"]["steps"] > 0 and state["physics"]["physics_late_steps"] >= 0
        assert out.wrench_ft is not None and np.linalg.norm(out.wrench_ft[:3]) < 0.5   # nothing touches the tool
        assert state["pegs"]["peg_1"]["state"] == "in_rack"
    finally:
        plant.stop()


def test_unknown_world_is_refused_with_the_valid_names():
    from etasl_ros_control.devices.scene_plant import ScenePlant
    from etasl_ros_control.devices.scene_sim import ToolKinematics
    from etasl_ros_control.exceptions import InputError

    with pytest.raises(InputError, match="mujoco, rules"):
        ScenePlant(load_layout(), ToolKinematics(), seed=1, noise=False, physics="bullet")


def test_fingers_close_at_the_grippers_speed_and_do_not_knock_the_peg_over():
    """The tool 0.15 mm beside the peg across the fingers: the first finger meets the peg at the servo's
    0.15 m/s (not 3 m/s, which knocked a peg 0.68 deg over in its slot), the peg is held within 0.1 deg
    of the tool axis."""
    layout = load_layout(None, {"peg_set": "h6"})
    scene = MujocoScene(layout, noise=False)
    T_grasp = layout.T_base_peg_in_slot(0) @ R_Z90
    T_grasp[:3, 3] += 0.15e-3 * T_grasp[:3, 0]
    drv = Driver(scene, shifted(T_grasp, -0.05))
    drv.move(T_grasp, 0.4, False)
    drv.hold(0.57, True)
    drv.move(shifted(T_grasp, -0.05), 0.5, True)
    assert scene.attached is scene.pegs[0]
    T_peg, T_tool = scene.world.peg_pose(0), scene.world.tool_pose()
    assert math.degrees(math.acos(min(1.0, float(np.dot(T_peg[:3, 2], T_tool[:3, 2]))))) < 0.1


def test_offline_cell_with_the_engine_inserts_a_peg():
    from etasl_ros_control.sequence.cell_sim import PHYSICS_TASK_PARAMS
    from etasl_ros_control.sequence.offline import OfflineConfig, run_offline

    res, run = run_offline(OfflineConfig(peg_set="h6", seed=1, physics="mujoco", n_pegs=1, record=False,
                                         task_params=dict(PHYSICS_TASK_PARAMS)))
    assert run.scene.state()["world"] == "mujoco"
    peg = res["pegs"][0]
    assert res["succeeded"] and peg["state"] == "inserted" and peg["inserted"]
    assert peg["max_force_n"] < 40.0                      # the task's force cap


@pytest.mark.parametrize("search,offset_mm", [(True, 1.0), (True, 1.5), (False, 1.5)])
def test_a_hole_estimate_off_beyond_the_chamfers_is_found_by_the_search(search, offset_mm):
    """The first scan puts the bar 1 mm (beyond both chamfers and the clearance) or 1.5 mm off: the spiral
    finds the hole on the first attempt; without it the first attempt ends on the surface (a retry)."""
    from etasl_ros_control.sequence.cell_sim import PHYSICS_TASK_PARAMS
    from etasl_ros_control.sequence.offline import OfflineConfig, run_offline

    res, _ = run_offline(OfflineConfig(peg_set="h6", seed=1, physics="mujoco", n_pegs=1, record=False,
                                       hole_bias_m=(offset_mm * 1e-3, 0.0, 0.0), bias_scans=1,
                                       task_params={**PHYSICS_TASK_PARAMS, "search": search}))
    peg = res["pegs"][0]
    if search:
        assert peg["contacts"] >= 1 and peg["retries"] == 0 and peg["inserted"]
        assert peg["search_time_s"] > 0.0 and peg["search_path_mm"] > 1.5
        assert peg["max_force_n"] < 40.0
    else:
        assert peg["contacts"] == 0 and peg["retries"] >= 1 and peg["search_time_s"] == 0.0


@pytest.mark.slow
@pytest.mark.parametrize("compliant", [True, False])
def test_a_tight_h6_fit_inserts_by_the_compliant_insertion(compliant):
    """h6 seed 5, peg 5 in hole 5: 1.4 um radial clearance, the peg held 0.08 deg off the hole axis (the
    grasp of a peg the camera saw 0.13 mm off). Rigid, it wedges 1-2 mm deep at every attempt; the
    compliant insertion turns the tool about the tip with the moment the bore exerts and inserts it."""
    from etasl_ros_control.sequence.cell_sim import PHYSICS_TASK_PARAMS
    from etasl_ros_control.sequence.offline import OfflineConfig, run_offline

    tp = dict(PHYSICS_TASK_PARAMS) if compliant else {"insert_vmax": 0.03}
    res, run = run_offline(OfflineConfig(peg_set="h6", seed=5, physics="mujoco", n_pegs=5, record=False,
                                         task_params=tp))
    st = run.scene.state()["pegs"]["peg_5"]
    assert 0.5 * (run.scene.holes[4].diameter - run.scene.pegs[4].diameter) < 2e-6
    if compliant:
        assert res["succeeded"] and st["passed"]
        assert max(p["max_force_n"] for p in res["pegs"]) < 40.0      # the task's force cap
    else:
        assert not res["succeeded"] and not st["passed"]
