"""A worker's compiled MuJoCo models, kept between trials and edited for the next one.

Compiling a scene is mostly copying the Panda's meshes into a new 38 MB model, the same meshes
every trial. Two trials whose scenes have the same structure (the same bodies, joints, geoms,
cameras and lights, by name and tree, in the same number) differ only in numbers: placements,
sizes, colours, masses, joint start states and a distractor's shape. So a trial whose structure a
kept model has is made by compiling its objects alone, without the robot (a few ms), copying
their compiled numbers into the kept model, and letting MuJoCo recompute what it derives at
``qpos0`` (``mj_setConst``). The result equals a fresh compile of the trial, array for array
(tests/e2e/scene_compose.rs); anything the copy would not cover makes the structures differ,
which means a fresh compile.

A model is taken out while an engine uses it and given back when the engine is dropped, so no
two engines ever share one.

A worker's first trial of a structure has no kept model to edit. Compiling the whole scene then
costs about 2 s in a fresh process (MuJoCo reads and processes the Panda's meshes) and 60-90 ms
after, and the compiler's copies of the meshes set the worker's peak memory. So a fresh compile
is also written to a cache on disk (harness/sim/mujoco/templates.rs) as MuJoCo's binary model, a
template, and a later miss, in any worker or process, loads it (about 0.1 s, and no compiler): a
structure's template is edited like a kept model, which makes a model of another trial this
trial's; a scene the edit does not cover (the cloth) has a template of its own, keyed by its whole
fragment. A template that does not load, or whose objects are not the trial's, is compiled again.
"""

import functools
import hashlib
import os
from collections import OrderedDict
from typing import Protocol

import mujoco
import numpy as np

from envs.mujoco_scene import compose, objects_alone

# Models kept per worker, besides the one in use: each is ~38 MB (the Panda's meshes). Two cover
# consecutive trials of a scene that draws 1-3 distractors more often than not.
KEPT = 2

# The object types whose compiled numbers the edit copies, by their field prefix.
OBJECTS = {
    "body": mujoco.mjtObj.mjOBJ_BODY,
    "geom": mujoco.mjtObj.mjOBJ_GEOM,
    "jnt": mujoco.mjtObj.mjOBJ_JOINT,
    "cam": mujoco.mjtObj.mjOBJ_CAMERA,
    "light": mujoco.mjtObj.mjOBJ_LIGHT,
    "site": mujoco.mjtObj.mjOBJ_SITE,
}
COUNTS = {"body": "nbody", "geom": "ngeom", "jnt": "njnt", "cam": "ncam", "light": "nlight", "site": "nsite"}

# Integer fields that are numbers of the trial rather than structure: copied, not compared.
EDITED_INTS = ("geom_type",)

# Position and velocity coordinates per joint type (free, ball, slide, hinge).
NQ = (7, 4, 1, 1)
NV = (6, 3, 1, 1)

# The per-coordinate and per-box fields the edit copies besides the objects' own rows.
COORDINATE_FIELDS = ("qpos0", "qpos_spring")
BOX_FIELD = "bvh_aabb"

# The robot's names (robosuite's prefixes): every other name of a scene is its objects'.
ROBOT_PREFIXES = ("robot0_", "gripper0_")


class NotEditable(Exception):
    """The objects' model cannot stand for the scene's (an unnamed object, a flex)."""


class Templates(Protocol):
    """The cache of templates on disk as the harness hands it over (harness/sim/mujoco/templates.rs,
    which checks each file's length and digest): a key's file, a new file, a file refused."""

    def find(self, key: str) -> str | None: ...

    def store(self, key: str, mjb: np.ndarray) -> None: ...

    def reject(self, key: str, reason: str) -> None: ...


def structure_key(objects: mujoco.MjModel) -> str:
    """A digest of everything in the objects' compiled model that is not a number of the trial:
    its sizes, names and every integer array but the edited ones."""
    h = hashlib.sha256()
    h.update(bytes(objects.names))
    for attr in sorted(dir(objects)):
        if attr.startswith("_") or attr in EDITED_INTS:
            continue
        value = getattr(objects, attr)
        if isinstance(value, int):
            h.update(f"{attr}={value};".encode())
        elif isinstance(value, np.ndarray) and value.dtype.kind in "iub":
            h.update(attr.encode())
            h.update(np.ascontiguousarray(value).tobytes())
    return h.hexdigest()


def template_key(objects: mujoco.MjModel, structure: str) -> str:
    """The key of a structure's template on disk: its structure key, and every number of the
    objects' model that the edit leaves as the template has it (the arrays it does not copy, the
    options, the visual settings). A template written by another version of the scene code, whose
    objects differ in any of those, is then another template, never this one."""
    h = hashlib.sha256(structure.encode())
    copied = _copied_fields(objects)
    for attr in sorted(dir(objects)):
        value = getattr(objects, attr)
        if not attr.startswith("_") and attr not in copied and isinstance(value, np.ndarray) and value.dtype.kind == "f":
            h.update(attr.encode())
            h.update(np.ascontiguousarray(value).tobytes())
    visual = ("global_", "quality", "headlight", "map", "scale", "rgba")
    settings = [objects.opt] + [getattr(objects.vis, part) for part in visual]
    for struct in settings:
        for attr in sorted(a for a in dir(struct) if not a.startswith("_")):
            value = np.asarray(getattr(struct, attr))
            if value.dtype.kind in "biuf":
                h.update(attr.encode())
                h.update(np.ascontiguousarray(value).tobytes())
    return h.hexdigest()


def _copied_fields(objects: mujoco.MjModel) -> set[str]:
    """The fields of the objects' model the edit copies into a full model."""
    fields = set(COORDINATE_FIELDS) | {BOX_FIELD} | set(_per_object_fields(objects, "dof", objects.nv))
    for prefix, count in COUNTS.items():
        fields.update(_per_object_fields(objects, prefix, getattr(objects, count)))
    return fields


def _per_object_fields(model: mujoco.MjModel, prefix: str, count: int) -> list[str]:
    """The fields of one object type that hold a row of numbers per object."""
    out = []
    for attr in dir(model):
        if not attr.startswith(prefix + "_"):
            continue
        value = getattr(model, attr)
        if isinstance(value, np.ndarray) and value.shape[:1] == (count,):
            if value.dtype.kind == "f" or attr in EDITED_INTS:
                out.append(attr)
    return out


class Edit:
    """Where each of the objects' rows lands in the full model: computed once per kept model,
    since every trial of its structure has the same names in the same places."""

    def __init__(self, full: mujoco.MjModel, objects: mujoco.MjModel):
        if objects.nflex or objects.neq:
            raise NotEditable("a flex or an equality constraint")
        # (field, rows in the objects' model, rows in the full model)
        self.rows: list[tuple[str, np.ndarray, np.ndarray]] = []
        self.scratch: mujoco.MjData | None = None  # the MjData mj_setConst works in, made at the first edit
        for prefix, obj in OBJECTS.items():
            n = getattr(objects, COUNTS[prefix])
            src = np.arange(n)
            dst = np.array([mujoco.mj_name2id(full, obj, mujoco.mj_id2name(objects, obj, i) or "") for i in src], dtype=int)
            if (dst < 0).any():
                raise NotEditable(f"a {prefix} without a name the full model has")
            for attr in _per_object_fields(objects, prefix, n):
                self.rows.append((attr, src, dst))
            if prefix == "jnt":
                self._joint_coordinates(full, objects, src, dst)
            if prefix == "body":
                self._bounding_volumes(full, objects, src, dst)

    def _joint_coordinates(self, full: mujoco.MjModel, objects: mujoco.MjModel, src: np.ndarray, dst: np.ndarray) -> None:
        q_src, q_dst, v_src, v_dst = [], [], [], []
        for i, j in zip(src, dst):
            t = objects.jnt_type[i]
            q_src += range(objects.jnt_qposadr[i], objects.jnt_qposadr[i] + NQ[t])
            q_dst += range(full.jnt_qposadr[j], full.jnt_qposadr[j] + NQ[t])
            v_src += range(objects.jnt_dofadr[i], objects.jnt_dofadr[i] + NV[t])
            v_dst += range(full.jnt_dofadr[j], full.jnt_dofadr[j] + NV[t])
        for attr in COORDINATE_FIELDS:
            self.rows.append((attr, np.array(q_src, dtype=int), np.array(q_dst, dtype=int)))
        for attr in _per_object_fields(objects, "dof", objects.nv):
            self.rows.append((attr, np.array(v_src, dtype=int), np.array(v_dst, dtype=int)))

    def _bounding_volumes(self, full: mujoco.MjModel, objects: mujoco.MjModel, src: np.ndarray, dst: np.ndarray) -> None:
        b_src, b_dst = [], []
        for i, j in zip(src, dst):
            if objects.body_bvhnum[i] != full.body_bvhnum[j]:
                raise NotEditable("a body whose bounding-volume tree differs")
            b_src += range(objects.body_bvhadr[i], objects.body_bvhadr[i] + objects.body_bvhnum[i])
            b_dst += range(full.body_bvhadr[j], full.body_bvhadr[j] + full.body_bvhnum[j])
        self.rows.append((BOX_FIELD, np.array(b_src, dtype=int), np.array(b_dst, dtype=int)))

    def apply(self, full: mujoco.MjModel, objects: mujoco.MjModel) -> None:
        for attr, src, dst in self.rows:
            getattr(full, attr)[dst] = getattr(objects, attr)[src]
        # Body masses and inertias feed what MuJoCo derives at qpos0 (dof_M0, invweight0, the
        # model's statistics), which the compiler would have computed last. Reset first: the
        # mocap poses a fresh MjData would take from this trial's body_pos.
        if self.scratch is None:
            self.scratch = mujoco.MjData(full)
        mujoco.mj_resetData(full, self.scratch)
        mujoco.mj_setConst(full, self.scratch)


# What a model is given back with: its structure key and its edit, or None (not to be kept).
Handle = tuple[str, Edit] | None


class KeptModels:
    """The worker's kept models, most recently given back last."""

    def __init__(self, kept: int = KEPT):
        self.kept = kept
        self.models: OrderedDict[str, tuple[mujoco.MjModel, Edit]] = OrderedDict()  # structure key -> (model, Edit)
        self.compiled = 0
        self.edited = 0
        self.loaded = 0  # templates loaded from disk (and edited)

    def take(self, objects_xml: str, editable: bool, templates: Templates | None = None) -> tuple[mujoco.MjModel, Handle]:
        """The model of a scene (its objects fragment), and the handle to give it back with (None:
        not to be kept). ``editable`` is False for a scene the edit does not cover (the cloth).
        ``templates`` is the cache on disk (harness/sim/mujoco/templates.rs), or None."""
        if self.kept == 0:
            self.compiled += 1
            return fresh(objects_xml), None
        if not editable:
            return self._whole(objects_xml, templates), None
        objects = mujoco.MjModel.from_xml_string(objects_alone(objects_xml))
        key = structure_key(objects)
        if key in self.models:
            full, edit = self.models.pop(key)
            edit.apply(full, objects)
            self.edited += 1
            return full, (key, edit)
        while len(self.models) >= self.kept:
            self.models.popitem(last=False)  # freed before the compile, so memory stays bounded
        on_disk = None if templates is None else template_key(objects, key)
        loaded = None if on_disk is None else editable_template(templates, on_disk, objects)
        if loaded is not None:
            full, edit = loaded
            edit.apply(full, objects)
            self.loaded += 1
            return full, (key, edit)
        self.compiled += 1
        full = fresh(objects_xml)
        try:
            edit = Edit(full, objects)
        except NotEditable:
            return full, None
        if on_disk is not None:
            store_template(templates, on_disk, full)
        return full, (key, edit)

    def _whole(self, objects_xml: str, templates: Templates | None) -> mujoco.MjModel:
        """A scene the edit does not cover: its own template, else a fresh compile stored as one."""
        key = None if templates is None else whole_key(objects_xml)
        full = None if key is None else load_template(templates, key)
        if full is not None:
            self.loaded += 1
            return full
        self.compiled += 1
        full = fresh(objects_xml)
        if key is not None:
            store_template(templates, key, full)
        return full

    def give_back(self, model: mujoco.MjModel, handle: Handle) -> None:
        if handle is None:
            return
        key, edit = handle
        self.models[key] = (model, edit)
        self.models.move_to_end(key)
        while len(self.models) > self.kept:
            self.models.popitem(last=False)


@functools.lru_cache(maxsize=1)
def worker_models() -> KeptModels:
    """The process's kept models (one worker per process). FLOWBENCH_KEPT_MODELS sets how many
    (0: every trial compiles afresh, without templates, as a reference for speed)."""
    return KeptModels(int(os.environ.get("FLOWBENCH_KEPT_MODELS", KEPT)))


def take(objects_xml: str, editable: bool, templates: Templates | None = None) -> tuple[mujoco.MjModel, Handle]:
    return worker_models().take(objects_xml, editable, templates)


def give_back(model: mujoco.MjModel, handle: Handle) -> None:
    worker_models().give_back(model, handle)


def prepare(scenes: list[tuple[str, bool]], templates: Templates) -> tuple[list[str | None], int]:
    """The driver's pre-pass (harness/sim/mujoco/prepass.rs), in a process of its own that ends
    before the workers start, so that the compiler's memory is never a worker's: each scene's
    template made sure of as a worker's miss would (found and checked, else compiled and stored),
    each template once. Returns each scene's template key (None: a scene whose model is not kept,
    which has no template) and how many scenes it compiled."""
    keys: list[str | None] = []
    made: dict[str, bool] = {}  # template key -> whether the cache holds it now
    compiled = 0
    for objects_xml, editable in scenes:
        objects = None
        if editable:
            objects = mujoco.MjModel.from_xml_string(objects_alone(objects_xml))
            key = template_key(objects, structure_key(objects))
        else:
            key = whole_key(objects_xml)
        if key not in made:
            found = load_template(templates, key) if objects is None else editable_template(templates, key, objects)
            made[key] = found is not None
            del found  # each template checked is freed before the next is loaded
            if not made[key]:
                compiled += 1
                made[key] = _compile_template(templates, key, objects_xml, objects)
        keys.append(key if made[key] else None)
    return keys, compiled


def _compile_template(templates: Templates, key: str, objects_xml: str, objects: mujoco.MjModel | None) -> bool:
    """A fresh compile stored as the template of ``key``, as a miss stores it; False for a scene
    whose model the edit cannot make (a worker compiles it every time)."""
    full = fresh(objects_xml)
    if objects is not None:
        try:
            Edit(full, objects)
        except NotEditable:
            return False
    store_template(templates, key, full)
    return True


def whole_key(objects_xml: str) -> str:
    """The key of a scene's own template: its whole fragment, every number of the trial in it (the
    robot and the code that composes it are the cache's stack)."""
    return hashlib.sha256(b"whole scene\n" + objects_xml.encode()).hexdigest()


def load_template(templates: Templates, key: str) -> mujoco.MjModel | None:
    """A template from disk, or None: the cache has none, or MuJoCo cannot load the one it has
    (refused, to be compiled again). The cache has checked the file's length and digest."""
    path = templates.find(key)
    if path is None:
        return None
    try:
        return mujoco.MjModel.from_binary_path(path)
    except ValueError as e:
        templates.reject(key, str(e))
        return None


def editable_template(templates: Templates, key: str, objects: mujoco.MjModel) -> tuple[mujoco.MjModel, Edit] | None:
    """A structure's template from disk with its edit, or None: also when its objects are not these
    (refused): what MuJoCo made of the file is checked, not only the file."""
    full = load_template(templates, key)
    if full is None:
        return None
    try:
        if not same_objects(full, objects):
            raise NotEditable("its objects are not the scene's")
        return full, Edit(full, objects)
    except NotEditable as e:
        templates.reject(key, str(e))
        return None


def store_template(templates: Templates, key: str, full: mujoco.MjModel) -> None:
    """Writes a fresh compile, before anything edits it, as the template of its key."""
    buffer = np.empty(mujoco.mj_sizeModel(full), dtype=np.uint8)
    mujoco.mj_saveModel(full, None, buffer)
    templates.store(key, buffer)


def same_objects(full: mujoco.MjModel, objects: mujoco.MjModel) -> bool:
    """Whether the full model's objects (every name not the robot's, in order, with the world)
    are the objects model's, type by type: a template of more or fewer distractors is not."""
    for prefix, obj in OBJECTS.items():
        count = COUNTS[prefix]
        names = [mujoco.mj_id2name(full, obj, i) or "" for i in range(getattr(full, count))]
        theirs = [mujoco.mj_id2name(objects, obj, i) or "" for i in range(getattr(objects, count))]
        if [n for n in names if not n.startswith(ROBOT_PREFIXES)] != theirs:
            return False
    return True


def fresh(objects_xml: str) -> mujoco.MjModel:
    """A newly compiled model of the scene: what a miss makes, and the reference the kept ones
    are tested against."""
    return mujoco.MjModel.from_xml_string(compose(objects_xml))


def differences(a: mujoco.MjModel, b: mujoco.MjModel) -> list[str]:
    """The fields in which two models differ: every array, and the statistics MuJoCo derives."""
    out = []
    for attr in dir(a):
        if attr.startswith("_"):
            continue
        value = getattr(a, attr)
        if isinstance(value, np.ndarray):
            other = getattr(b, attr)
            if value.shape != other.shape or not np.array_equal(value, other, equal_nan=True):
                out.append(attr)
    for attr in ("meaninertia", "meanmass", "meansize", "extent", "center"):
        if not np.array_equal(np.asarray(getattr(a.stat, attr)), np.asarray(getattr(b.stat, attr))):
            out.append("stat." + attr)
    return out
