"""Builds a SAPIEN 3 scene from flowbench's engine-neutral bodies, with the Panda converted from
the very robosuite MJCF that the MuJoCo backend composes (compiled by MuJoCo, so its bodies,
joints, masses, inertias, armature, damping and meshes are MuJoCo's own numbers).

Why Python here: building articulations and render shapes is many small SAPIEN calls on
numpy arrays; the stepping and the control law stay in Rust (harness/sim/sapien.rs).

A body tree is plain data, the same for the robot and the objects:
    {"name", "pose": [x, y, z, qw, qx, qy, qz] (in the parent), "kinematic" (a top-level body
     that the harness moves), "joint": None | {"name",
     "kind": "hinge" | "slide" | "free", "axis", "range", "damping", "frictionloss",
     "armature"}, "mass", "com": [7], "inertia": [3] (principal, at "com"), "geoms": [...],
     "children": [...]}
and a geom: {"kind": "box" | "sphere" | "capsule" | "cylinder" | "mesh", "size" (box half
sizes; sphere [r]; capsule and cylinder [r, half length], along the local z axis as in MuJoCo),
"mesh" (an index into the robot's mesh table), "pose": [7], "rgba", "friction", "contype",
"conaffinity", "visual"}.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Sequence
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # SAPIEN is imported only when a scene is built (World)
    from sapien import Entity, Pose
    from sapien.physx import PhysxArticulation, PhysxMaterial, PhysxRigidBaseComponent, PhysxRigidBodyComponent
    from sapien.render import RenderCameraComponent

# A body tree or a geom as above, and the builder's input (harness/sim/sapien/builder_input.rs).
Body = dict[str, Any]
Spec = dict[str, Any]
# A body's shapes while it is built: {"collision": [PhysX shapes], "visual": [render shapes]}.
Shapes = dict[str, list[Any]]

# The observation camera's shader (see `World.__init__`): position and segmentation only.
OBSERVATION_SHADER = os.path.join(os.path.dirname(os.path.abspath(__file__)), "sapien_observation_shader")

# MuJoCo's capsules and cylinders lie along their local z, PhysX's and SAPIEN's along x: this
# rotation (−90° about y) takes x to z.
_X_TO_Z = [np.sqrt(0.5), 0.0, -np.sqrt(0.5), 0.0]
# MuJoCo's frictionloss is dry friction; PhysX has none per joint. A drive with no stiffness and
# this much damping per N·m of frictionloss, capped at the frictionloss, acts the same way: it
# holds the joint below 1 mm/s (or mrad/s) and resists with the full frictionloss above it.
_DRY_FRICTION_DAMPING_PER_N = 1000.0
# MuJoCo resolves an overlap softly (solref 0.02: a 20 ms time constant, so a 5 mm overlap backs
# out at about 0.25 m/s); PhysX by default removes it in one step, which throws a light object
# that a grasp pose starts a few millimetres into (the mug's rim under the palm). Capped here.
_MAX_DEPENETRATION_MPS = 0.25
# Bodies that MuJoCo lets have no mass (sites' frames): PhysX links need some.
_MIN_MASS = 1e-5
_MIN_INERTIA = 1e-9


def _pose(sapien: ModuleType, v: Sequence[float]) -> Pose:
    return sapien.Pose(np.asarray(v[:3], dtype=np.float64), np.asarray(v[3:7], dtype=np.float64))


def _quat_x_to(axis: Sequence[float]) -> list[float]:
    """A rotation (w, x, y, z) taking the x axis to ``axis``: PhysX joints act along their x."""
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    x = np.array([1.0, 0.0, 0.0])
    c = float(np.dot(x, a))
    if c < -1.0 + 1e-12:
        return [0.0, 0.0, 0.0, 1.0]
    v = np.cross(x, a)
    q = np.array([1.0 + c, v[0], v[1], v[2]])
    return list(q / np.linalg.norm(q))


def _quat_mul(a: Sequence[float], b: Sequence[float]) -> list[float]:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return [
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    ]


# ---------------------------------------------------------------------------------------------
# The Panda, from the compiled robosuite MJCF.


@functools.lru_cache(maxsize=1)
def robot_tree() -> dict[str, Any]:
    """The robot-only MJCF compiled by MuJoCo: its body tree (root ``robot0_base``), the mesh
    table (vertices, triangles), the TCP site's body and pose, and the actuators by joint."""
    import mujoco

    from envs.mujoco_scene import robot_xml

    m = mujoco.MjModel.from_xml_string(robot_xml())

    def name(obj: mujoco.mjtObj, i: int) -> str:
        return mujoco.mj_id2name(m, obj, i) or ""

    meshes = []
    for i in range(m.nmesh):
        va, vn = m.mesh_vertadr[i], m.mesh_vertnum[i]
        fa, fn = m.mesh_faceadr[i], m.mesh_facenum[i]
        vertices = np.array(m.mesh_vert[va : va + vn], dtype=np.float32)
        meshes.append((vertices, np.array(m.mesh_face[fa : fa + fn], dtype=np.uint32)))

    def rgba(g: int) -> list[float]:
        mat = m.geom_matid[g]
        return [float(x) for x in (m.mat_rgba[mat] if mat >= 0 else m.geom_rgba[g])]

    kinds = {
        int(mujoco.mjtGeom.mjGEOM_BOX): "box",
        int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere",
        int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule",
        int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder",
        int(mujoco.mjtGeom.mjGEOM_MESH): "mesh",
    }
    joint_kinds = {int(mujoco.mjtJoint.mjJNT_HINGE): "hinge", int(mujoco.mjtJoint.mjJNT_SLIDE): "slide"}

    bodies = {}
    for b in range(1, m.nbody):
        geoms = []
        for g in range(m.ngeom):
            if m.geom_bodyid[g] != b:
                continue
            kind = kinds[int(m.geom_type[g])]
            s = m.geom_size[g]
            size = {"box": list(s[:3]), "sphere": [s[0]], "capsule": [s[0], s[1]], "cylinder": [s[0], s[1]], "mesh": []}[kind]
            geoms.append(
                {
                    "kind": kind,
                    "size": [float(x) for x in size],
                    "mesh": int(m.geom_dataid[g]),
                    "pose": [float(x) for x in (*m.geom_pos[g], *m.geom_quat[g])],
                    "rgba": rgba(g),
                    "friction": float(m.geom_friction[g][0]),
                    "contype": int(m.geom_contype[g]),
                    "conaffinity": int(m.geom_conaffinity[g]),
                    # MuJoCo draws geom groups 0–2 by default: the collision meshes too.
                    "visual": int(m.geom_group[g]) <= 2,
                }
            )
        joint = None
        if m.body_jntnum[b] == 1:
            j = m.body_jntadr[b]
            d = m.jnt_dofadr[j]
            joint = {
                "name": name(mujoco.mjtObj.mjOBJ_JOINT, j),
                "kind": joint_kinds[int(m.jnt_type[j])],
                "axis": [float(x) for x in m.jnt_axis[j]],
                "pos": [float(x) for x in m.jnt_pos[j]],
                "range": [float(x) for x in m.jnt_range[j]] if m.jnt_limited[j] else [0.0, 0.0],
                "damping": float(m.dof_damping[d]),
                "frictionloss": float(m.dof_frictionloss[d]),
                "armature": float(m.dof_armature[d]),
            }
        bodies[b] = {
            "name": name(mujoco.mjtObj.mjOBJ_BODY, b),
            "pose": [float(x) for x in (*m.body_pos[b], *m.body_quat[b])],
            "joint": joint,
            "mass": float(m.body_mass[b]),
            "com": [float(x) for x in (*m.body_ipos[b], *m.body_iquat[b])],
            "inertia": [float(x) for x in m.body_inertia[b]],
            "geoms": geoms,
            "children": [],
            "parent": int(m.body_parentid[b]),
        }
    for b, body in bodies.items():
        if body["parent"] in bodies:
            bodies[body["parent"]]["children"].append(body)
    roots = [body for body in bodies.values() if body["parent"] == 0]
    assert len(roots) == 1, "the robot MJCF has one root body"
    s = m.site("gripper0_grip_site").id
    tcp_pose = [float(x) for x in (*m.site_pos[s], *m.site_quat[s])]
    tcp = {"body": name(mujoco.mjtObj.mjOBJ_BODY, m.site_bodyid[s]), "pose": tcp_pose}
    # Joint-transmission actuators: the arm's torque motors (their ctrlrange clamps the
    # controller's torques) and the fingers' position servos (kp, force range).
    actuators = {}
    for a in range(m.nu):
        j = m.actuator_trnid[a][0]
        actuators[name(mujoco.mjtObj.mjOBJ_JOINT, j)] = {
            "kp": float(m.actuator_gainprm[a][0]) if m.actuator_biasprm[a][1] != 0 else 0.0,
            "ctrlrange": [float(x) for x in m.actuator_ctrlrange[a]],
            "force": float(np.max(np.abs(m.actuator_forcerange[a]))) if m.actuator_forcelimited[a] else float("inf"),
        }
    # robosuite's world sets the physics step (2 ms); both engines step at it.
    return {"root": roots[0], "meshes": meshes, "tcp": tcp, "actuators": actuators, "timestep": float(m.opt.timestep)}


@functools.lru_cache(maxsize=None)
def _flat_mesh(index: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A mesh as un-indexed triangles with face normals (flat shading, as MuJoCo draws it)."""
    v, f = robot_tree()["meshes"][index]
    tri = v[f.reshape(-1)].reshape(-1, 3, 3)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    verts = np.ascontiguousarray(tri.reshape(-1, 3), dtype=np.float32)
    normals = np.ascontiguousarray(np.repeat(n, 3, axis=0), dtype=np.float32)
    faces = np.arange(len(verts), dtype=np.uint32).reshape(-1, 3)
    uvs = np.zeros((len(verts), 2), dtype=np.float32)
    return verts, faces, normals, uvs


# ---------------------------------------------------------------------------------------------
# Collision filtering as MuJoCo does it.


def _weld_groups(root: Body, world_welded: bool) -> tuple[dict[str, str], dict[str, str]]:
    """MuJoCo filters contacts within a weld group (bodies joined without a joint) and between a
    weld group and its parent's, unless either is welded to the world. Returns each body's weld
    group ("world" for a fixed root and what hangs on it without a joint) and each jointed
    group's parent group."""
    weld, parent_of = {}, {}
    # A free root (a toy car) has its free joint, so it starts a group of its own.
    assert world_welded == (root["joint"] is None), "a fixed root has no joint, a free root a free one"
    # Depth first, parents before children, with an explicit stack (see `_articulation`).
    stack = [(root, "world")]
    while stack:
        body, parent_weld = stack.pop()
        w = parent_weld if body["joint"] is None else body["name"]
        if w != parent_weld:
            parent_of[w] = parent_weld
        weld[body["name"]] = w
        stack.extend((c, w) for c in reversed(body["children"]))
    return weld, parent_of


def _ignore_bits(root: Body, world_welded: bool) -> dict[str, int]:
    """SAPIEN's group 2 per body: two shapes of one articulation whose bits meet never collide.
    One bit per weld group of several bodies, one per filtered parent–child weld pair."""
    weld, parent_of = _weld_groups(root, world_welded)
    bits = {}
    next_bit = 0

    def new_bit() -> int:
        nonlocal next_bit
        assert next_bit < 32, "too many weld groups for SAPIEN's 32-bit ignore group"
        next_bit += 1
        return 1 << (next_bit - 1)

    members = {}
    for body, w in weld.items():
        members.setdefault(w, []).append(body)
    group_bits = {w: 0 for w in members}
    for w, bodies in members.items():
        if len(bodies) > 1:
            group_bits[w] |= new_bit()
    for w, pw in parent_of.items():
        if pw != "world":
            b = new_bit()
            group_bits[w] |= b
            group_bits[pw] |= b
    for body, w in weld.items():
        bits[body] = group_bits[w]
    return bits


# ---------------------------------------------------------------------------------------------
# Building.


class World:
    """One trial's SAPIEN scene and the handles the Rust engine reads and drives."""

    def __init__(self, spec: Spec):
        import sapien

        self.sapien = sapien
        cfg = sapien.physx.PhysxSceneConfig()
        # Reruns must be bit-identical (docs/conventions.md).
        cfg.enable_enhanced_determinism = True
        sapien.physx.set_scene_config(cfg)
        bc = sapien.physx.get_body_config()
        bc.solver_position_iterations = int(spec["solver_position_iterations"])
        bc.solver_velocity_iterations = int(spec["solver_velocity_iterations"])
        # MuJoCo never puts bodies to sleep; a sleeping PhysX body would ignore its joint forces.
        bc.sleep_threshold = 0.0
        sapien.physx.set_body_config(bc)
        self.scene = sapien.Scene()
        self.dt = robot_tree()["timestep"]
        self.scene.set_timestep(self.dt)
        self._materials = {}
        self._next_id_group = 1
        # name → entity, for poses and labels
        self.entities = {}
        # joint name → (articulation, dof index)
        self.joints = {}
        # articulations other than the robot that carry joint damping, with their damping vectors
        self.damped = []
        # free bodies: name → articulation (a free root) or None (a dynamic actor)
        self.free = {}

        self._lights(spec)
        fl = spec["floor_rgb"]
        self.scene.add_ground(
            float(spec["floor_z"]), render_material=sapien.render.RenderMaterial(base_color=[fl[0], fl[1], fl[2], 1.0])
        )

        robot = robot_tree()
        self.robot = self._articulation(robot["root"], fixed=True, robot=True)
        self.robot_names = sorted(_names(robot["root"]))
        self.tcp_body, self.tcp_in_body = robot["tcp"]["body"], _pose(sapien, robot["tcp"]["pose"])
        self.robot_joint_names = [j.name for j in self.robot.get_active_joints()]
        self.torque_range = np.zeros((self.robot.dof, 2))
        for i, j in enumerate(self.robot.get_active_joints()):
            a = robot["actuators"][j.name]
            self.torque_range[i] = a["ctrlrange"]
            if a["kp"] > 0:
                # The fingers' position servos mirror MuJoCo's (kp, ±force) as PhysX drives.
                j.set_drive_properties(a["kp"], 0.0, a["force"], "force")

        for body in spec["bodies"]:
            self._top_level(body)

        # The observation camera draws with the project's own shader: position and segmentation
        # only (about 2.5× faster on lavapipe than SAPIEN's default shaders, whose lighting,
        # deferred and composite passes it skips, and the same depth and labels to the bit). A
        # frame with colour comes from a second camera at the same pose with SAPIEN's default
        # shaders, made the first time a model asks for colour (`render`).
        cam = spec["camera"]
        self.camera_spec = cam
        self.camera = self.add_camera(cam["name"], OBSERVATION_SHADER)
        self.rgb_camera = None

    def add_camera(self, name: str, shader: str) -> RenderCameraComponent:
        """A camera at the observation's pose and intrinsics, drawing with ``shader`` (a SAPIEN
        shader folder). The folder is SAPIEN's global setting for new cameras: it is put back
        as it was, whatever happens."""
        sapien, cam = self.sapien, self.camera_spec
        before = sapien.render.get_camera_shader_dir()
        sapien.render.set_camera_shader_dir(shader)
        try:
            fovy = float(np.deg2rad(cam["fovy_deg"]))
            camera = self.scene.add_camera(name, int(cam["width"]), int(cam["height"]), fovy, 0.01, 10.0)
        finally:
            sapien.render.set_camera_shader_dir(before)
        camera.entity.set_pose(_pose(sapien, cam["pose"]))
        return camera

    def _lights(self, spec: Spec) -> None:
        # MuJoCo lights the scene with its headlight (ambient 0.1, diffuse 0.4 from the camera)
        # and the scene's two directional lights; SAPIEN has no headlight, and an ambient 0.3
        # stands in for it. Only RGB depends on this, not depth or labels.
        self.scene.set_ambient_light([0.3, 0.3, 0.3])
        for direction, color in spec["lights"]:
            self.scene.add_directional_light(direction, color, shadow=False)

    def _material(self, friction: float) -> PhysxMaterial:
        key = round(float(friction), 6)
        if key not in self._materials:
            self._materials[key] = self.sapien.physx.PhysxMaterial(key, key, 0.0)
        return self._materials[key]

    def _shapes(self, builder: Shapes, body: Body, ignore_bits: int, id_group: int) -> None:
        sapien = self.sapien
        meshes = robot_tree()["meshes"]
        groups = [1, 1, ignore_bits, id_group]
        for g in body["geoms"]:
            kind, size = g["kind"], g["size"]
            pose = list(g["pose"])
            if kind in ("capsule", "cylinder"):
                pose = pose[:3] + _quat_mul(pose[3:], _X_TO_Z)
            p = _pose(sapien, pose)
            collides = g["contype"] != 0 or g["conaffinity"] != 0
            if collides:
                mat = self._material(g["friction"])
                if kind == "box":
                    shape = sapien.physx.PhysxCollisionShapeBox(half_size=size, material=mat)
                elif kind == "sphere":
                    shape = sapien.physx.PhysxCollisionShapeSphere(radius=size[0], material=mat)
                elif kind == "capsule":
                    shape = sapien.physx.PhysxCollisionShapeCapsule(radius=size[0], half_length=size[1], material=mat)
                elif kind == "cylinder":
                    shape = sapien.physx.PhysxCollisionShapeCylinder(radius=size[0], half_length=size[1], material=mat)
                else:
                    # MuJoCo collides a mesh as its convex hull; PhysX cooks the same hull.
                    shape = sapien.physx.PhysxCollisionShapeConvexMesh(meshes[g["mesh"]][0], [1.0, 1.0, 1.0], mat)
                shape.local_pose = p
                groups[0], groups[1] = g["contype"], g["conaffinity"]
                shape.set_collision_groups(list(groups))
                builder["collision"].append(shape)
            if g["visual"]:
                rm = sapien.render.RenderMaterial(base_color=list(g["rgba"]))
                if kind == "box":
                    v = sapien.render.RenderShapeBox(size, rm)
                elif kind == "sphere":
                    v = sapien.render.RenderShapeSphere(size[0], rm)
                elif kind == "capsule":
                    v = sapien.render.RenderShapeCapsule(size[0], size[1], rm)
                elif kind == "cylinder":
                    v = sapien.render.RenderShapeCylinder(size[0], size[1], rm)
                else:
                    v = sapien.render.RenderShapeTriangleMesh(*_flat_mesh(g["mesh"]), rm)
                v.local_pose = p
                builder["visual"].append(v)

    def _entity(self, body: Body, component: PhysxRigidBaseComponent, shapes: Shapes) -> Entity:
        """An entity with the body's collision shapes on ``component`` and its visuals."""
        sapien = self.sapien
        for s in shapes["collision"]:
            component.attach(s)
        entity = sapien.Entity()
        entity.name = body["name"]
        entity.add_component(component)
        if shapes["visual"]:
            rb = sapien.render.RenderBodyComponent()
            for v in shapes["visual"]:
                rb.attach(v)
            entity.add_component(rb)
        self.entities[body["name"]] = entity
        return entity

    def _component(self, body: Body, component: PhysxRigidBodyComponent, shapes: Shapes) -> Entity:
        """As ``_entity``, for a moving body: MuJoCo's mass, centre and inertia, no damping."""
        component.mass = max(float(body["mass"]), _MIN_MASS)
        component.cmass_local_pose = _pose(self.sapien, body["com"])
        component.inertia = np.maximum(np.asarray(body["inertia"], dtype=np.float32), _MIN_INERTIA)
        component.max_depenetration_velocity = _MAX_DEPENETRATION_MPS
        # MuJoCo bodies have no velocity damping; PhysX gives links 0.05 by default.
        component.linear_damping = 0.0
        component.angular_damping = 0.0
        return self._entity(body, component, shapes)

    def _articulation(self, root: Body, fixed: bool, robot: bool = False) -> PhysxArticulation:
        """An articulation from a body tree: one link per body, fixed joints for bodies that
        MuJoCo welds to their parent."""
        sapien = self.sapien
        bits = _ignore_bits(root, world_welded=fixed)
        id_group = self._next_id_group
        self._next_id_group += 1
        links = []
        damping = []

        # Depth first, parents before children (the order the links are added in), with an
        # explicit stack: a recursive closure would hold `self` in a reference cycle, and the
        # whole scene (meshes, render buffers, hundreds of MB) would wait for Python's cycle
        # collector after the episode dropped it instead of being freed there and then.
        stack = [(root, None, _pose(sapien, root["pose"]))]
        while stack:
            body, parent_link, pose_in_parent = stack.pop()
            shapes = {"collision": [], "visual": []}
            self._shapes(shapes, body, bits[body["name"]], id_group)
            comp = sapien.physx.PhysxArticulationLinkComponent(parent_link)
            entity = self._component(body, comp, shapes)
            comp.name = body["name"]
            j = body["joint"]
            joint = comp.joint
            if parent_link is None:
                joint.type = "fixed" if fixed else "undefined"
                entity.pose = pose_in_parent
            elif j is None or j["kind"] == "free":
                joint.type = "fixed"
                joint.pose_in_parent = pose_in_parent
                joint.pose_in_child = sapien.Pose()
            else:
                pos = j.get("pos", [0.0, 0.0, 0.0])
                in_child = sapien.Pose(np.asarray(pos, dtype=np.float64), np.asarray(_quat_x_to(j["axis"]), dtype=np.float64))
                joint.name = j["name"]
                lo, hi = j["range"]
                if j["kind"] == "hinge":
                    # A MuJoCo hinge without limits spins freely.
                    joint.type = "revolute" if hi > lo else "revolute_unwrapped"
                    limit = [[lo, hi]] if hi > lo else [[-np.inf, np.inf]]
                else:
                    joint.type = "prismatic"
                    limit = [[lo, hi]] if hi > lo else [[-np.inf, np.inf]]
                joint.pose_in_child = in_child
                joint.pose_in_parent = pose_in_parent * in_child
                joint.limit = np.array(limit, dtype=np.float32)
                joint.armature = np.array([j["armature"]], dtype=np.float32)
                # PhysX gives every articulation joint Coulomb friction proportional to its
                # reaction force (coefficient 0.05): tens of N·m in a loaded arm joint. MuJoCo has
                # no such term; its frictionloss is modelled below.
                joint.friction = 0.0
                fl = float(j["frictionloss"])
                if fl > 0 and not (robot and robot_tree()["actuators"].get(j["name"], {}).get("kp", 0.0) > 0):
                    joint.set_drive_properties(0.0, fl * _DRY_FRICTION_DAMPING_PER_N, fl, "force")
                    joint.set_drive_velocity_target(0.0)
                damping.append(float(j["damping"]))
            links.append(entity)
            stack.extend((c, comp, _pose(sapien, c["pose"])) for c in reversed(body["children"]))

        for e in links:
            self.scene.add_entity(e)
        art = links[0].find_component_by_type(sapien.physx.PhysxArticulationLinkComponent).articulation
        art.name = root["name"]
        art.set_qpos(np.zeros(art.dof, dtype=np.float32))
        for i, j in enumerate(art.get_active_joints()):
            self.joints[j.name] = (art, i)
        if not robot and any(d > 0 for d in damping):
            self.damped.append((art, np.asarray(damping, dtype=np.float64)))
        if robot:
            self.robot_joint_damping = np.asarray(damping, dtype=np.float64)
        return art

    def _top_level(self, body: Body) -> None:
        sapien = self.sapien
        j = body["joint"]
        free = j is not None and j["kind"] == "free"
        if body["children"]:
            art = self._articulation(body, fixed=not free)
            if free:
                self.free[body["name"]] = art
            return
        shapes = {"collision": [], "visual": []}
        self._shapes(shapes, body, 0, 0)
        if body.get("kinematic"):
            # Moved by the harness (set_kinematic_target), not by contacts or gravity.
            comp = sapien.physx.PhysxRigidDynamicComponent()
            comp.kinematic = True
            entity = self._component(body, comp, shapes)
        elif free:
            comp = sapien.physx.PhysxRigidDynamicComponent()
            entity = self._component(body, comp, shapes)
            self.free[body["name"]] = None
        else:
            entity = self._entity(body, sapien.physx.PhysxRigidStaticComponent(), shapes)
        entity.pose = _pose(sapien, body["pose"])
        self.scene.add_entity(entity)

    # -----------------------------------------------------------------------------------------

    def render(self, rgb: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Linear depth along the optical axis (NaN where nothing was hit), entity labels (−1
        for none) and, with ``rgb``, the colours as bytes (else None), each row-major with row 0
        at the top.

        Without colour the observation camera draws (the project's shader); with it, the camera
        with SAPIEN's default shaders draws all three in one render rather than two. Both give
        the same depth and labels to the bit (tests/e2e/sapien_shader.rs)."""
        if rgb and self.rgb_camera is None:
            self.rgb_camera = self.add_camera(self.camera_spec["name"] + "_rgb", "default")
        camera = self.rgb_camera if rgb else self.camera
        self.scene.update_render()
        camera.take_picture()
        return pictures(camera, default_shaders=rgb, rgb=rgb)


def pictures(camera: RenderCameraComponent, default_shaders: bool, rgb: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """A camera's last picture as `World.render` returns it; ``default_shaders`` says which
    shaders drew it, which decides how an undrawn pixel is told."""
    pos = camera.get_picture("Position")
    seg = camera.get_picture("Segmentation")
    # SAPIEN's camera space is OpenGL's (x right, y up, looking along −z). The 4th channel is
    # the default shaders' depth-buffer value, 1 where nothing was drawn, and the project
    # shader's 1 where something was drawn, 0 elsewhere (envs/sapien_observation_shader/).
    drawn = pos[..., 3] < 1.0 if default_shaders else pos[..., 3] > 0.0
    depth = np.where(drawn, -pos[..., 2], np.nan).astype(np.float32)
    labels = seg[..., 1].astype(np.int32)
    labels[labels == 0] = -1
    colours = None
    if rgb:
        c = camera.get_picture("Color")
        colours = np.ascontiguousarray((np.clip(c[..., :3], 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8))
    return np.ascontiguousarray(depth), np.ascontiguousarray(labels), colours


def _names(body: Body) -> list[str]:
    out = [body["name"]]
    for c in body["children"]:
        out.extend(_names(c))
    return out


def build(spec: Spec) -> World:
    return World(spec)
