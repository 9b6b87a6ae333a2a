"""Physics labels: close a free-floating Panda on the object, shake, check it is still held.

pybullet in DIRECT mode (no display). The object is the union of its coacd convex hulls with the
library's mass, centre of mass and friction; the gripper is the Panda hand (0.81 kg) with two
prismatic fingers driven by velocity motors of bounded force, held by a fixed constraint whose
target is moved to shake. Many grasps are simulated side by side in one world (each in its own
cell, 2 m apart), so one ``stepSimulation`` advances them all.

Every constant lives in :class:`PhysicsConfig`.
"""

from __future__ import annotations

import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from grasplab_core import gripper as G

PAD_THICKNESS = 0.012
"""Finger pad thickness along the closing axis in simulation, m."""


@dataclass(frozen=True)
class PhysicsConfig:
    """All constants of the shake test (SI units).

    Attributes:
        timestep: simulation step, s.
        substeps: solver substeps per step.
        close_force: maximum force of each finger motor, N (the Panda's continuous force is 70 N).
        close_speed: finger closing speed, m/s.
        close_seconds: closing phase (gravity off, the object floats in place).
        settle_seconds: hold with gravity on before shaking.
        shake_seconds: duration of the shake.
        shake_hz: shake frequency.
        shake_translation: amplitude of the translation along the approach axis, m.
        shake_rotation: amplitude of the rotation about the approach axis, rad.
        shake_tilt: amplitude of the rotation about the hand's y axis, rad (GraspGen's shake axis).
        hold_force: maximum force of the constraint that moves the hand, N.
        gear_force: maximum force of the constraint that couples the two fingers, N.
        gravity: m/s^2, along world -z.
        fling_distance: an object farther than this from the hand at the end is "flung", m.
        cell: spacing of the side-by-side simulations, m.
        batch: grasps simulated together.
    """

    timestep: float = 1.0 / 240.0
    substeps: int = 2
    close_force: float = 20.0
    close_speed: float = 0.1
    close_seconds: float = 0.6
    settle_seconds: float = 0.25
    shake_seconds: float = 1.0
    shake_hz: float = 2.0
    shake_translation: float = 0.03
    shake_rotation: float = 0.4
    shake_tilt: float = 0.3
    hold_force: float = 2000.0
    gear_force: float = 100.0
    gravity: float = 9.81
    fling_distance: float = 0.3
    cell: float = 2.0
    batch: int = 32


@dataclass
class PhysicsResult:
    """Labels of n grasps.

    Attributes:
        success: (n,) int64 0/1, object in gripper after shaking (ACRONYM's ``object_in_gripper``).
        closing_linear, closing_angular: (n,) object motion in the hand frame while closing, m / rad.
        shaking_linear, shaking_angular: (n,) object motion in the hand frame while shaking, m / rad.
        failure: (n,) str, '' or why a simulation was discarded ('exploded').
    """

    success: np.ndarray
    closing_linear: np.ndarray
    closing_angular: np.ndarray
    shaking_linear: np.ndarray
    shaking_angular: np.ndarray
    failure: np.ndarray


def gripper_urdf() -> str:
    """URDF of the free Panda hand in the ACRONYM frame (fingers slide along +-x)."""
    d = G.panda_mesh_dir()
    rot = "0 0 -1.5707963267948966"
    # Finger pads as boxes (inner face at the joint's y = 0): pybullet would otherwise use the
    # convex hull of the tapered finger mesh, whose slanted faces squeeze objects out.
    pad = {"pad_w": G.FINGER_THICKNESS, "pad_t": PAD_THICKNESS, "pad_y": PAD_THICKNESS / 2,
           "pad_l": G.TIP_DEPTH - G.FINGER_BASE_DEPTH, "pad_z": (G.TIP_DEPTH - G.FINGER_BASE_DEPTH) / 2}
    finger = """
  <link name="{name}">
    <contact><lateral_friction value="1.0"/><spinning_friction value="0.1"/></contact>
    <inertial><origin xyz="0 0.01 0.02"/><mass value="0.1"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
    <collision><origin xyz="0 {pad_y} {pad_z}"/><geometry><box size="{pad_w} {pad_t} {pad_l}"/></geometry></collision>
  </link>
  <joint name="{name}_joint" type="prismatic">
    <parent link="hand"/><child link="{name}"/>
    <origin rpy="{rpy}" xyz="0 0 {z}"/><axis xyz="0 1 0"/>
    <limit effort="{effort}" lower="0.0" upper="0.04" velocity="0.2"/>
  </joint>"""
    return f"""<?xml version="1.0"?>
<robot name="panda_hand">
  <link name="hand">
    <inertial><origin xyz="0 0 0"/><mass value="0.81"/>
      <inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
    <collision><origin rpy="{rot}"/><geometry><mesh filename="{d / 'hand.obj'}"/></geometry></collision>
  </link>{finger.format(name='left', rpy=rot, z=G.FINGER_BASE_DEPTH, effort=1000, **pad)}{
        finger.format(name='right', rpy='0 0 1.5707963267948966', z=G.FINGER_BASE_DEPTH, effort=1000, **pad)}
</robot>
"""


def _quat_from_matrix(r: np.ndarray) -> list[float]:
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(r).as_quat().tolist()  # x, y, z, w as pybullet


def _pose_mat(pos: tuple, quat: tuple) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    t = np.eye(4)
    t[:3, :3] = Rotation.from_quat(quat).as_matrix()
    t[:3, 3] = pos
    return t


def _relative_motion(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Linear (m) and angular (rad) difference of two (4, 4) poses."""
    lin = float(np.linalg.norm(a[:3, 3] - b[:3, 3]))
    r = a[:3, :3].T @ b[:3, :3]
    ang = float(np.arccos(np.clip((np.trace(r) - 1) / 2, -1, 1)))
    return lin, ang


class ShakeSimulator:
    """A pybullet world that labels grasps of one object at a time.

    Args:
        hulls: list of (V_i, 3) convex hull vertex arrays, object frame, m.
        mass: object mass, kg.
        com: (3,) centre of mass, object frame, m.
        friction: object friction coefficient.
        cfg: constants.
    """

    def __init__(self, hulls: list[np.ndarray], mass: float, com: np.ndarray, friction: float,
                 cfg: PhysicsConfig | None = None) -> None:
        import pybullet as pb

        if not hulls:
            raise ValueError("object has no convex hulls (build the library with hulls)")
        self.cfg = cfg or PhysicsConfig()
        self.pb = pb
        self.client = pb.connect(pb.DIRECT)
        pb.setPhysicsEngineParameter(fixedTimeStep=self.cfg.timestep, numSubSteps=self.cfg.substeps,
                                     numSolverIterations=50, physicsClientId=self.client)
        self.hulls = [np.asarray(h, np.float64) for h in hulls]
        self.mass, self.com, self.friction = float(mass), np.asarray(com, np.float64), float(friction)
        tmp = Path(tempfile.mkdtemp(prefix="grasplab-sim-"))
        self._tmp = tmp
        self._urdf = tmp / "hand.urdf"
        self._urdf.write_text(gripper_urdf())
        # pybullet turns every 'o' group of an .obj into one convex piece of a compound shape
        self._hull_file = tmp / "hulls.obj"
        from grasplab_datagen.objects.hulls import write_hull_obj

        write_hull_obj(self._hull_file, self.hulls)

    def close(self) -> None:
        """Disconnect the physics client and remove the temporary URDF/hull files."""
        try:
            self.pb.disconnect(self.client)
        except Exception:  # already disconnected
            pass
        shutil.rmtree(self._tmp, ignore_errors=True)

    def __enter__(self) -> ShakeSimulator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def label(self, obj_from_grasp: np.ndarray) -> PhysicsResult:
        """Simulate every grasp (n, 4, 4) and return its labels."""
        n = len(obj_from_grasp)
        parts = [self._batch(obj_from_grasp[s:s + self.cfg.batch]) for s in range(0, n, self.cfg.batch)]
        if not parts:
            z = np.zeros(0)
            return PhysicsResult(z.astype(np.int64), z, z, z, z, np.zeros(0, dtype=str))
        return PhysicsResult(*[np.concatenate([getattr(p, k) for p in parts])
                               for k in ("success", "closing_linear", "closing_angular", "shaking_linear",
                                         "shaking_angular", "failure")])

    def _batch(self, poses: np.ndarray) -> PhysicsResult:
        pb, c, cfg = self.pb, self.client, self.cfg
        pb.resetSimulation(physicsClientId=c)
        pb.setPhysicsEngineParameter(fixedTimeStep=cfg.timestep, numSubSteps=cfg.substeps, physicsClientId=c)
        pb.setGravity(0, 0, 0, physicsClientId=c)
        k = len(poses)
        shape = pb.createCollisionShape(pb.GEOM_MESH, fileName=str(self._hull_file), physicsClientId=c)
        objs, grippers, cons, world_from_grasp = [], [], [], []
        for i in range(k):
            offset = np.eye(4)
            offset[0, 3] = cfg.cell * (i % 16)
            offset[1, 3] = cfg.cell * (i // 16)
            o = pb.createMultiBody(baseMass=self.mass, baseCollisionShapeIndex=shape,
                                   basePosition=offset[:3, 3].tolist(), baseInertialFramePosition=self.com.tolist(),
                                   physicsClientId=c)
            pb.changeDynamics(o, -1, lateralFriction=self.friction, spinningFriction=0.001, physicsClientId=c)
            w = offset @ poses[i]
            g = pb.loadURDF(str(self._urdf), w[:3, 3].tolist(), _quat_from_matrix(w[:3, :3]), physicsClientId=c)
            for j in (0, 1):
                pb.resetJointState(g, j, 0.04, physicsClientId=c)
                pb.changeDynamics(g, j, lateralFriction=1.0, physicsClientId=c)
                pb.setJointMotorControl2(g, j, pb.VELOCITY_CONTROL, targetVelocity=-cfg.close_speed,
                                         force=cfg.close_force, physicsClientId=c)
            # the Panda's fingers are coupled (URDF mimic): a gear constraint keeps them symmetric
            gear = pb.createConstraint(g, 0, g, 1, pb.JOINT_GEAR, [1, 0, 0], [0, 0, 0], [0, 0, 0], physicsClientId=c)
            pb.changeConstraint(gear, gearRatio=-1, erp=0.1, maxForce=cfg.gear_force, physicsClientId=c)
            cid = pb.createConstraint(g, -1, -1, -1, pb.JOINT_FIXED, [0, 0, 0], [0, 0, 0], w[:3, 3].tolist(),
                                      childFrameOrientation=_quat_from_matrix(w[:3, :3]), physicsClientId=c)
            pb.changeConstraint(cid, maxForce=cfg.hold_force, physicsClientId=c)
            objs.append(o)
            grippers.append(g)
            cons.append(cid)
            world_from_grasp.append(w)

        def grasp_from_obj() -> list[np.ndarray]:
            out = []
            for o, g in zip(objs, grippers, strict=True):
                wo = _pose_mat(*pb.getBasePositionAndOrientation(o, physicsClientId=c))
                wg = _pose_mat(*pb.getBasePositionAndOrientation(g, physicsClientId=c))
                out.append(np.linalg.inv(wg) @ wo)
            return out

        start = grasp_from_obj()
        for _ in range(int(cfg.close_seconds / cfg.timestep)):
            pb.stepSimulation(physicsClientId=c)
        closed = grasp_from_obj()
        pb.setGravity(0, 0, -cfg.gravity, physicsClientId=c)
        for _ in range(int(cfg.settle_seconds / cfg.timestep)):
            pb.stepSimulation(physicsClientId=c)
        steps = int(cfg.shake_seconds / cfg.timestep)
        from scipy.spatial.transform import Rotation

        for s in range(steps):
            phase = np.sin(2 * np.pi * cfg.shake_hz * s * cfg.timestep)
            local = np.eye(4)
            local[:3, :3] = Rotation.from_rotvec([0, cfg.shake_tilt * phase, cfg.shake_rotation * phase]).as_matrix()
            local[2, 3] = cfg.shake_translation * phase
            for cid, w in zip(cons, world_from_grasp, strict=True):
                t = w @ local
                pb.changeConstraint(cid, t[:3, 3].tolist(), _quat_from_matrix(t[:3, :3]), maxForce=cfg.hold_force,
                                    physicsClientId=c)
            pb.stepSimulation(physicsClientId=c)
        end = grasp_from_obj()
        res = {key: np.zeros(k) for key in ("closing_linear", "closing_angular", "shaking_linear", "shaking_angular")}
        success = np.zeros(k, dtype=np.int64)
        failure = np.full(k, "", dtype=object)
        for i in range(k):
            res["closing_linear"][i], res["closing_angular"][i] = _relative_motion(start[i], closed[i])
            res["shaking_linear"][i], res["shaking_angular"][i] = _relative_motion(closed[i], end[i])
            if not np.all(np.isfinite(end[i])):
                failure[i] = "exploded"
                continue
            if np.linalg.norm(end[i][:3, 3]) > cfg.fling_distance:
                continue  # dropped or flung: a failure, not a discarded simulation
            touch = [len(pb.getContactPoints(objs[i], grippers[i], -1, j, physicsClientId=c)) > 0 for j in (0, 1)]
            success[i] = int(all(touch))
        return PhysicsResult(success, res["closing_linear"], res["closing_angular"], res["shaking_linear"],
                             res["shaking_angular"], failure.astype(str))
