"""Physics labels: close a free-floating Panda on the object, shake it, check the object is still held.

pybullet in DIRECT mode (no display). The object is the union of its convex hulls (coacd) with the
library's mass, centre of mass and full inertia tensor (principal axes as the inertial frame); the
hand is the Panda's collision meshes (the hand's hull, the real finger hulls, in the frame of
:func:`grasplab_core.gripper.collision_mesh`, which matches ACRONYM's collision mesh). Every hull
is shrunk by the collision margin Bullet grows it by, so the shapes that collide keep their size.

The protocol (every constant in :class:`PhysicsConfig`, saved with the labels):

1. **close**, gravity off, the object floating: both fingers on velocity motors (``close_speed``,
   at most ``close_force``). Once both touch the object, the motors give way to a joint force
   that ramps up to ``close_force`` and a gear constraint couples the fingers as the Panda's
   mimic joint does (velocity motors next to a gear, or pressing on a thin wall, do not converge
   in Bullet's solver: one finger then closes through the wall). The phase ends
   ``close_hold_seconds`` after full force, or after ``close_seconds``;
2. **settle** with gravity on, then **shake**: the hand, held by a constraint of bounded force,
   follows a sinusoid along and about its approach axis and about its y axis, returns, settles;
   these phases run at ``shake_substeps`` solver steps per 1/240 s (at one, Bullet lets a squarely
   held light cube spin out of the fingers as the hand turns);
3. **success** (ACRONYM's ``object_in_gripper``): both fingers still touch the object. An object
   that touches no part of the hand and has moved 5 cm from where it was grasped is lost, and the
   simulation of that grasp stops there.

**A label is a function of the pose, the object and the config, nothing else.** Each grasp runs in
a world of its own (the object at the origin, its frame the world frame, the hand removed with
all its contacts afterwards), and the solver always runs all its iterations, so labels do not
depend on order, chunking, workers or what was simulated before (bit-identical trajectories,
``tests/datagen/test_physics.py``).

The constants are calibrated on ACRONYM's FleX-labelled mug and measured on the held-out table by
``benchmarks/bench_physics_fidelity.py`` (``reports/physics_fidelity.json``, ``docs/physics.md``).
"""

from __future__ import annotations

import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from grasplab_core import gripper as G

LOST_CHECK_STEPS = 6
"""While squeezing, every this many steps: an object touching no part of the hand is checked for loss."""
LOST_DISTANCE = 0.05
"""An untouched object whose centre of mass moved this far from where the hand closed on it is lost, m."""
TOUCH_STEPS = 6
"""Steps the velocity motors keep pressing after both fingers first touch (they stop the fingers
on the object) before the squeeze force takes over."""
URDF_MARGIN = 0.001
"""Collision margin pybullet gives every shape of a URDF, m (fixed at load time)."""
TARGET_CHUNK = 256
"""Grasps whose shake targets are turned into quaternions in one batch (bounds the memory to ~8 MB)."""
HAND_HULL_VERTICES = 32
"""The hand's hull (102 vertices) reduced to this many by farthest point sampling: the collision
cost grows with the vertex count; the hull of the kept vertices lies within the original."""


@dataclass(frozen=True)
class PhysicsConfig:
    """All constants of the shake test (SI units); the defaults are the calibrated ones (docs/physics.md).

    Attributes:
        timestep: simulation step, s.
        substeps: solver substeps per step while closing.
        shake_substeps: solver substeps per step once gravity is on (settle, shake, settle): the shake
            turns the hand by up to 0.05 rad per 1/240 s step, and at that step Bullet lets a
            squarely held 10 g cube spin out of an 8 N grip (docs/physics.md); half the step holds it.
        solver_iterations: sequential-impulse iterations per substep (always all of them).
        margin: Bullet collision margin of the object's hulls, m (the hulls are shrunk by it first;
            the hand's URDF shapes have pybullet's fixed 1 mm, :data:`URDF_MARGIN`, likewise).
        close_force: force of each finger, N: the motors' limit while closing, then the squeeze.
        close_speed: finger closing speed, m/s.
        close_seconds: closing phase (gravity off, the object floats in place).
        squeeze_ramp_seconds: once both fingers touch, their force rises linearly to close_force
            over this time (a step from 0 to close_force on a 15 g finger is a hammer blow).
        close_hold_seconds: the closing phase ends this long after the squeeze reached full force
            (or after close_seconds, whichever comes first).
        settle_seconds: hold with gravity on before shaking.
        shake_seconds: duration of the shake.
        shake_hz: shake frequency.
        shake_translation: amplitude of the translation along the approach axis, m.
        shake_rotation: amplitude of the rotation about the approach axis, rad.
        shake_tilt: amplitude of the rotation about the hand's y axis, rad (GraspGen's shake axis).
        finger_friction: Coulomb friction of the finger surfaces; Bullet multiplies it with the
            object's (ACRONYM's 1.0), so this is the effective coefficient. Calibrated: FleX's
            labels behave like 0.18 (docs/physics.md), not like the files' nominal 1.0.
        spinning_friction: torsional friction of a contact, m (torque = this x normal force x the
            object's spinning friction of 1); a point contact has none, a pad of radius r about 2/3 r.
        friction_anchor: Bullet's friction anchors on the finger contacts (static friction holds a
            contact point where it first touched; without them, held objects creep and low
            friction lets them spin out).
        contact_stiffness: stiffness of a finger contact, N/m; 0 = rigid (Bullet's penetration
            recovery); a rubber pad is compliant (pybullet's Panda uses 30000).
        contact_damping: damping of a compliant finger contact, N s/m.
        contact_threshold: Bullet's contact breaking threshold, m: shapes closer than this get contact
            points (speculative ones while apart), and every AABB is grown by it; pybullet's default
            is 0.02.
        cone_friction: Bullet's implicit friction cone (one direction along the slip) rather than
            its pyramid of two fixed directions.
        finger_mass: kg per finger.
        hand_mass: kg.
        hold_force: maximum force of the constraint that moves the hand, N.
        gear_force: maximum force of the constraint that couples the two fingers, N.
        gravity: m/s^2, along the object frame's -z.
    """

    timestep: float = 1.0 / 240.0
    substeps: int = 1
    shake_substeps: int = 2
    solver_iterations: int = 20
    margin: float = 0.001
    close_force: float = 8.0
    close_speed: float = 0.2
    close_seconds: float = 0.5
    squeeze_ramp_seconds: float = 0.05
    close_hold_seconds: float = 0.05
    settle_seconds: float = 0.03
    shake_seconds: float = 0.5
    shake_hz: float = 2.0
    shake_translation: float = 0.03
    shake_rotation: float = 0.7
    shake_tilt: float = 0.5
    finger_friction: float = 0.18
    spinning_friction: float = 0.0
    friction_anchor: bool = True
    contact_stiffness: float = 0.0
    contact_damping: float = 0.0
    contact_threshold: float = 0.02
    cone_friction: bool = True
    finger_mass: float = 0.015
    hand_mass: float = 0.73
    hold_force: float = 2000.0
    gear_force: float = 100.0
    gravity: float = 9.81


@dataclass
class PhysicsResult:
    """Labels of n grasps.

    Attributes:
        success: (n,) int64 0/1, object in gripper after shaking (ACRONYM's ``object_in_gripper``).
        closing_linear, closing_angular: (n,) motion of the object frame relative to the hand while
            closing, m / rad (ACRONYM's ``object_motion_during_closing_*``).
        shaking_linear, shaking_angular: (n,) the same while shaking.
        failure: (n,) str, '' or why a simulation was discarded ('exploded').
        fingers: (n, 2) finger joint positions at the end (left, right: each finger's inner face
            from the hand's yz-plane), m; their sum is the final opening.
    """

    success: np.ndarray
    closing_linear: np.ndarray
    closing_angular: np.ndarray
    shaking_linear: np.ndarray
    shaking_angular: np.ndarray
    failure: np.ndarray
    fingers: np.ndarray


def gripper_urdf(cfg: PhysicsConfig | None = None, hand_mesh: str | Path | None = None,
                 finger_mesh: str | Path | None = None) -> str:
    """URDF of the free Panda hand in the ACRONYM hand frame (fingers slide along +-x).

    The hand and finger collision meshes are the ones of :func:`grasplab_core.gripper.collision_mesh`
    (pybullet makes each a convex hull; the finger mesh is convex already), placed exactly as there:
    joint value q is the distance of a finger's inner face from the hand's yz-plane (0.04 = open).

    The masses and the centres of mass are used as written. The inertia tensors are not: without
    ``URDF_USE_INERTIA_FROM_FILE`` (which the labeller does not pass) pybullet gives each link the
    inertia of a solid box of its collision shape's bounds and that mass (the hand 0.87 / 3.27 / 2.98
    g m^2, each finger 5.4 / 5.8 / 2.2 mg m^2 about x / y / z); the calibration was made so.

    Args:
        cfg: constants (masses).
        hand_mesh, finger_mesh: mesh files in the frames of pybullet_data's ``hand.obj`` /
            ``finger.obj`` (default: those files).
    """
    cfg = cfg or PhysicsConfig()
    d = G.panda_mesh_dir()
    hand_mesh = hand_mesh or d / "hand.obj"
    finger_mesh = finger_mesh or d / "finger.obj"
    fm = cfg.finger_mass
    fi = fm * 1e-3  # written for a URDF reader; pybullet replaces it (see above)
    finger = """
  <link name="{name}">
    <inertial><origin xyz="{cx} 0 0.027"/><mass value="{fm}"/>
      <inertia ixx="{fi}" ixy="0" ixz="0" iyy="{fi}" iyz="0" izz="{fi}"/></inertial>
    <collision><origin rpy="0 0 {rot}"/><geometry><mesh filename="{mesh}"/></geometry></collision>
  </link>
  <joint name="{name}_joint" type="prismatic">
    <parent link="hand"/><child link="{name}"/>
    <origin xyz="0 0 {z}"/><axis xyz="{ax} 0 0"/>
    <limit effort="1000" lower="0.0" upper="{q}" velocity="1.0"/>
  </joint>"""
    common = {"fm": fm, "fi": fi, "mesh": finger_mesh, "z": G.FINGER_BASE_DEPTH, "q": G.MAX_OPENING / 2}
    hi = cfg.hand_mass * 2e-3
    return f"""<?xml version="1.0"?>
<robot name="panda_hand">
  <link name="hand">
    <inertial><origin xyz="0 0 0"/><mass value="{cfg.hand_mass}"/>
      <inertia ixx="{hi}" ixy="0" ixz="0" iyy="{hi}" iyz="0" izz="{hi}"/></inertial>
    <collision><origin rpy="0 0 {np.pi / 2!r}"/><geometry><mesh filename="{hand_mesh}"/></geometry></collision>
  </link>{finger.format(name='left', rot=repr(-np.pi / 2), ax=1, cx=0.012, **common)}{
        finger.format(name='right', rot=repr(np.pi / 2), ax=-1, cx=-0.012, **common)}
</robot>
"""


def record_physics(out: Path, cfg: PhysicsConfig, what: str = "labels") -> None:
    """Record the effective physics constants of a labelling run in ``out/physics.json``; refuse a resume
    whose constants differ (a default that changed between the runs included), so that a folder never
    mixes labels of two physics.

    Raises:
        InputError: ``out`` holds ``what`` made with other constants, or from before they were
            recorded (a ``config.json`` without ``physics.json``).
    """
    import json
    from dataclasses import asdict

    from grasplab_core.errors import InputError
    from grasplab_core.files import atomic_write_text

    out = Path(out)
    now = asdict(cfg)
    rec = out / "physics.json"
    if rec.exists():
        try:
            old = json.loads(rec.read_text())
        except ValueError:
            old = None
        if not isinstance(old, dict):
            raise InputError(f"{rec}: not a physics record (damaged?); use another --out")
        diff = sorted(k for k in set(old) | set(now) if old.get(k) != now.get(k))
        if diff:
            k = diff[0]
            raise InputError(f"--out {out} holds {what} made with other physics constants ({k} was "
                             f"{old.get(k)!r}, now {now.get(k)!r}; {len(diff)} differ); delete it to start over, "
                             "or use another --out")
    elif (out / "config.json").exists():
        raise InputError(f"--out {out} holds {what} from before their physics constants were recorded "
                         f"(no {rec.name}); delete it to start over, or use another --out")
    atomic_write_text(rec, json.dumps(now, indent=2, sort_keys=True) + "\n")


def _quats(r: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations -> (..., 4) quaternions x, y, z, w (pybullet's order)."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(r.reshape(-1, 3, 3)).as_quat().reshape(*r.shape[:-2], 4)


def _matrices(pos: np.ndarray, quat: np.ndarray) -> np.ndarray:
    """(k, 3) positions + (k, 4) quaternions -> (k, 4, 4)."""
    from scipy.spatial.transform import Rotation

    t = np.zeros((len(pos), 4, 4))
    t[:, :3, :3] = Rotation.from_quat(quat).as_matrix()
    t[:, :3, 3] = pos
    t[:, 3, 3] = 1.0
    return t


def _relative_motion(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Linear (m) and angular (rad) difference of (k, 4, 4) poses ``a`` and ``b``."""
    lin = np.linalg.norm(a[:, :3, 3] - b[:, :3, 3], axis=1)
    r = np.einsum("kji,kjl->kil", a[:, :3, :3], b[:, :3, :3])
    ang = np.arccos(np.clip((np.trace(r, axis1=1, axis2=2) - 1) / 2, -1, 1))
    return lin, ang


def shake_trajectory(cfg: PhysicsConfig) -> np.ndarray:
    """(steps, 4, 4) hand targets of the shake, in the hand frame at rest (identity = no motion)."""
    from scipy.spatial.transform import Rotation

    steps = int(round(cfg.shake_seconds / cfg.timestep))
    phase = np.sin(2 * np.pi * cfg.shake_hz * (np.arange(steps) + 1) * cfg.timestep)
    local = np.tile(np.eye(4), (steps, 1, 1))
    rotvec = np.stack([np.zeros(steps), cfg.shake_tilt * phase, cfg.shake_rotation * phase], axis=1)
    local[:, :3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    local[:, 2, 3] = cfg.shake_translation * phase
    return local


def principal_inertia(inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Principal moments (3,) kg m^2 and the (3, 3) rotation whose columns are the principal axes."""
    moments, axes = np.linalg.eigh(0.5 * (inertia + inertia.T))
    if np.linalg.det(axes) < 0:
        axes[:, 2] *= -1
    return np.maximum(moments, 1e-12), axes


class ShakeSimulator:
    """A pybullet world that labels grasps of one object.

    Args:
        hulls: list of (V_i, 3) convex hull vertex arrays, object frame, m.
        mass: object mass, kg.
        com: (3,) centre of mass, object frame, m.
        friction: object friction coefficient.
        cfg: constants.
        inertia: (3, 3) inertia tensor about the centre of mass, object axes, kg m^2; None = that of
            a uniform solid box of the hulls' bounds (what pybullet would assume).
    """

    def __init__(self, hulls: list[np.ndarray], mass: float, com: np.ndarray, friction: float,
                 cfg: PhysicsConfig | None = None, inertia: np.ndarray | None = None) -> None:
        import pybullet as pb

        if not hulls:
            raise ValueError("object has no convex hulls (build the library with hulls)")
        self.cfg = cfg or PhysicsConfig()
        self.pb = pb
        self.hulls = [np.asarray(h, np.float64) for h in hulls]
        self.mass, self.com, self.friction = float(mass), np.asarray(com, np.float64), float(friction)
        if inertia is None:
            ext = np.ptp(np.concatenate(self.hulls), axis=0)
            inertia = np.diag(self.mass / 12 * (ext[[1, 0, 0]] ** 2 + ext[[2, 2, 1]] ** 2))
        self.moments, axes = principal_inertia(np.asarray(inertia, np.float64))
        self.inertial_quat = _quats(axes).tolist()
        self.obj_from_inertial = np.eye(4)
        self.obj_from_inertial[:3, :3] = axes
        self.obj_from_inertial[:3, 3] = self.com
        self.client = pb.connect(pb.DIRECT)
        tmp = Path(tempfile.mkdtemp(prefix="grasplab-sim-"))
        self._tmp = tmp
        import trimesh

        from grasplab_datagen.objects.hulls import shrink_hull, write_hull_obj

        # every hull shrunk by the margin that Bullet grows it by: the collision shapes keep their size
        # (pybullet gives URDF shapes a fixed margin; changeDynamics does not change it for URDF links)
        meshes = {}
        for part in ("hand", "finger"):
            v = trimesh.load(G.panda_mesh_dir() / f"{part}.obj", force="mesh").convex_hull.vertices
            if part == "hand" and HAND_HULL_VERTICES:  # collision cost grows with the vertex count
                from grasplab_core.sampling import farthest_point_sampling

                v = v[farthest_point_sampling(v, HAND_HULL_VERTICES, seed=0)]
            meshes[part] = tmp / f"{part}.obj"
            write_hull_obj(meshes[part], [shrink_hull(v, URDF_MARGIN)])
        m = self.cfg.margin
        self._urdf = tmp / "hand.urdf"
        self._urdf.write_text(gripper_urdf(self.cfg, meshes["hand"], meshes["finger"]))
        # pybullet turns every 'o' group of an .obj into one convex piece of a compound shape
        self._hull_file = tmp / "hulls.obj"
        write_hull_obj(self._hull_file, [shrink_hull(h, m) for h in self.hulls])
        self._shake = shake_trajectory(self.cfg)
        self._shape: int | None = None
        self._object: tuple[int, tuple] | None = None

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
        """Simulate every grasp (n, 4, 4) ``obj_from_grasp`` and return its labels."""
        poses = np.asarray(obj_from_grasp, np.float64).reshape(-1, 4, 4)
        n = len(poses)
        out = {k: np.zeros(n) for k in ("closing_linear", "closing_angular", "shaking_linear", "shaking_angular")}
        success = np.zeros(n, dtype=np.int64)
        failure = np.full(n, "", dtype=object)
        fingers = np.zeros((n, 2))
        import gc

        collecting = gc.isenabled()
        gc.disable()  # the step loop allocates only short-lived tuples: no cycles to collect
        try:
            for i in range(n):
                if i % TARGET_CHUNK == 0:  # the shake's hand targets of the next grasps, in one batch
                    chunk = poses[i:i + TARGET_CHUNK, None] @ self._shake[None]  # (k, steps, 4, 4)
                    tpos, tquat = chunk[..., :3, 3], _quats(chunk[..., :3, :3])
                    pquat = _quats(poses[i:i + TARGET_CHUNK, :3, :3])
                j = i % TARGET_CHUNK
                r = self._one(poses[i], pquat[j].tolist(), tpos[j].tolist(), tquat[j].tolist())
                success[i] = r.pop("success")
                failure[i] = r.pop("failure")
                fingers[i] = r.pop("fingers")
                for key, v in r.items():
                    out[key][i] = v
        finally:
            if collecting:
                gc.enable()
        return PhysicsResult(success, out["closing_linear"], out["closing_angular"], out["shaking_linear"],
                             out["shaking_angular"], failure.astype(str), fingers)

    def _one(self, pose: np.ndarray, quat: list, tpos: list, tquat: list) -> dict:
        """One grasp in a world of its own: the object at the origin, the hand at ``pose``.

        Args:
            pose: (4, 4) obj_from_grasp.
            quat: its rotation as a quaternion (x, y, z, w).
            tpos, tquat: (steps, 3) and (steps, 4) the hand's shake targets, object frame
                (``pose @ shake_trajectory(cfg)``).
        """
        pb, c, cfg = self.pb, self.client, self.cfg
        if self._shape is None:
            pb.setPhysicsEngineParameter(fixedTimeStep=cfg.timestep, numSubSteps=cfg.substeps,
                                         numSolverIterations=cfg.solver_iterations, solverResidualThreshold=0.0,
                                         deterministicOverlappingPairs=1,
                                         contactBreakingThreshold=cfg.contact_threshold,
                                         enableConeFriction=int(cfg.cone_friction), physicsClientId=c)
            self._shape = pb.createCollisionShape(pb.GEOM_MESH, fileName=str(self._hull_file), physicsClientId=c)
        shape = self._shape
        pb.setGravity(0, 0, 0, physicsClientId=c)
        # every grasp: numSubSteps changes for the shake, and Bullet's contact breaking threshold is
        # one global of the process (another simulator in it may have set its own)
        pb.setPhysicsEngineParameter(numSubSteps=cfg.substeps, contactBreakingThreshold=cfg.contact_threshold,
                                     physicsClientId=c)
        pos = pose[:3, 3].tolist()
        if self._object is None:  # the object body stays in the world; every grasp starts it at rest
            o = pb.createMultiBody(baseMass=self.mass, baseCollisionShapeIndex=shape, basePosition=[0, 0, 0],
                                   baseInertialFramePosition=self.com.tolist(),
                                   baseInertialFrameOrientation=self.inertial_quat, physicsClientId=c)
            pb.changeDynamics(o, -1, lateralFriction=self.friction, spinningFriction=1.0, rollingFriction=0.0,
                              localInertiaDiagonal=self.moments.tolist(), linearDamping=0.0, angularDamping=0.0,
                              collisionMargin=cfg.margin, activationState=pb.ACTIVATION_STATE_DISABLE_SLEEPING,
                              physicsClientId=c)
            self._object = (o, pb.getBasePositionAndOrientation(o, physicsClientId=c))
        o, rest = self._object
        pb.resetBasePositionAndOrientation(o, rest[0], rest[1], physicsClientId=c)
        pb.resetBaseVelocity(o, [0, 0, 0], [0, 0, 0], physicsClientId=c)
        g = pb.loadURDF(str(self._urdf), pos, quat, physicsClientId=c)
        pb.changeDynamics(g, -1, linearDamping=0.0, angularDamping=0.0,
                          activationState=pb.ACTIVATION_STATE_DISABLE_SLEEPING, physicsClientId=c)
        for j in (0, 1):
            pb.resetJointState(g, j, G.MAX_OPENING / 2, physicsClientId=c)
            pb.changeDynamics(g, j, lateralFriction=cfg.finger_friction, spinningFriction=cfg.spinning_friction,
                              rollingFriction=0.0, jointDamping=0.0, frictionAnchor=int(cfg.friction_anchor), physicsClientId=c)
            if cfg.contact_stiffness > 0:
                pb.changeDynamics(g, j, contactStiffness=cfg.contact_stiffness, contactDamping=cfg.contact_damping,
                                  physicsClientId=c)
        # closing: velocity motors (close_speed, at most close_force); the object floats, so the two
        # fingers meet it as a coupled hand would
        pb.setJointMotorControlArray(g, [0, 1], pb.VELOCITY_CONTROL, targetVelocities=[-cfg.close_speed] * 2,
                                     forces=[cfg.close_force] * 2, physicsClientId=c)
        cid = pb.createConstraint(g, -1, -1, -1, pb.JOINT_FIXED, [0, 0, 0], [0, 0, 0], pos,
                                  childFrameOrientation=quat, physicsClientId=c)
        pb.changeConstraint(cid, maxForce=cfg.hold_force, physicsClientId=c)
        inertial_from_obj = np.linalg.inv(self.obj_from_inertial)

        def grasp_from_obj() -> np.ndarray:
            (po, qo), (pg, qg) = (pb.getBasePositionAndOrientation(b, physicsClientId=c) for b in (o, g))
            m = _matrices(np.array([po, pg]), np.array([qo, qg]))
            return np.linalg.inv(m[1]) @ m[0] @ inertial_from_obj

        gear: list[int] = []
        ramp = [0]
        touching = [0]

        def squeeze_from_now() -> None:
            """Both fingers touch: from now on they press with the closing force, coupled as the Panda's.

            A gear constraint next to velocity motors pressing on an object barely converges in
            Bullet's sequential-impulse solver (a blocked finger lets the other one close through a
            thin wall), so once both fingers touch, the motors give way to a joint force and the gear
            (the URDF mimic of the real hand) holds the fingers symmetric.
            """
            pb.setJointMotorControlArray(g, [0, 1], pb.VELOCITY_CONTROL, forces=[0, 0], physicsClientId=c)
            k = pb.createConstraint(g, 0, g, 1, pb.JOINT_GEAR, [1, 0, 0], [0, 0, 0], [0, 0, 0], physicsClientId=c)
            pb.changeConstraint(k, gearRatio=-1, erp=0.2, maxForce=cfg.gear_force, physicsClientId=c)
            gear.append(k)

        lost = [False]

        def run(seconds: float, targets: bool = False, closing: bool = False) -> None:
            """Step ``seconds`` (or along the hand's shake targets); stop early once the object is lost.

            While ``closing``, also stop once the squeeze has been at full force for close_hold_seconds.
            """
            steps = len(tpos) if targets else int(round(seconds / cfg.timestep))
            for t in range(steps):
                if lost[0] or (closing and ramp[0] * cfg.timestep >= cfg.squeeze_ramp_seconds + cfg.close_hold_seconds):
                    return
                if gear and t % LOST_CHECK_STEPS == 0 and not pb.getContactPoints(o, g, physicsClientId=c):
                    # touching no part of the hand while squeezed: it is falling (nothing can catch it
                    # again but the hand, which only moves on the shake trajectory); a failure
                    if away() > LOST_DISTANCE:
                        lost[0] = True
                        return
                if gear:  # a joint force lasts one step; it ramps up over squeeze_ramp_seconds
                    ramp[0] += 1
                    f = -cfg.close_force * min(1.0, ramp[0] * cfg.timestep / cfg.squeeze_ramp_seconds)
                    pb.setJointMotorControlArray(g, [0, 1], pb.TORQUE_CONTROL, forces=[f, f], physicsClientId=c)
                if targets:
                    pb.changeConstraint(cid, tpos[t], tquat[t], maxForce=cfg.hold_force, physicsClientId=c)
                pb.stepSimulation(physicsClientId=c)
                if not gear:
                    if touching[0] or {p[4] for p in pb.getContactPoints(o, g, physicsClientId=c)} >= {0, 1}:
                        touching[0] += 1  # the motors first stop the fingers on the object
                    if touching[0] > TOUCH_STEPS:
                        squeeze_from_now()

        def away() -> float:
            """How far the object's centre of mass moved in the hand frame since closing, m."""
            now = grasp_from_obj()
            return float(np.linalg.norm((now @ com_h)[:3] - (closed_ref[0] @ com_h)[:3]))

        com_h = np.r_[self.com, 1.0]
        start = grasp_from_obj()
        closed_ref = [start]
        run(cfg.close_seconds, closing=True)
        closed = grasp_from_obj()
        closed_ref[0] = closed
        if not gear:  # closed on nothing (or on one side only): press anyway
            squeeze_from_now()
        pb.setGravity(0, 0, -cfg.gravity, physicsClientId=c)
        if cfg.shake_substeps != cfg.substeps:
            pb.setPhysicsEngineParameter(numSubSteps=cfg.shake_substeps, physicsClientId=c)
        run(cfg.settle_seconds)
        run(0, targets=True)
        pb.changeConstraint(cid, pos, quat, maxForce=cfg.hold_force, physicsClientId=c)
        run(cfg.settle_seconds)  # back at rest, a last settle before the check
        end = grasp_from_obj()
        cl, ca = _relative_motion(start[None], closed[None])
        sl, sa = _relative_motion(closed[None], end[None])
        out = {"closing_linear": cl[0], "closing_angular": ca[0], "shaking_linear": sl[0], "shaking_angular": sa[0],
               "fingers": [s[0] for s in pb.getJointStates(g, [0, 1], physicsClientId=c)]}
        if not np.all(np.isfinite(end)):
            self._clear(o, g, (cid, *gear))
            return {**out, "success": 0, "failure": "exploded"}
        held = not lost[0] and all(len(pb.getContactPoints(o, g, -1, j, physicsClientId=c)) > 0 for j in (0, 1))
        self._clear(o, g, (cid, *gear))
        return {**out, "success": int(held), "failure": ""}

    def _clear(self, o: int, g: int, constraints: tuple[int, ...]) -> None:
        """Remove a grasp's hand and constraints (and with the hand every contact it had)."""
        pb, c = self.pb, self.client
        for k in constraints:
            pb.removeConstraint(k, physicsClientId=c)
        pb.removeBody(g, physicsClientId=c)
