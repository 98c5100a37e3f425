"""`flowbench doctor`'s checks of the embedded interpreter's engines: each imports what the
harness imports, makes the smallest thing that exercises it, and returns a one-line detail (the
versions); a failed check raises, and the harness prints the exception as that check's line."""

import numpy as np

# A box on a plane under a light, seen by a fixed camera: a rendered frame of it is not blank.
MJCF = """
<mujoco>
  <worldbody>
    <light pos="0 0 2"/>
    <geom type="plane" size="1 1 0.1" rgba="0.2 0.3 0.8 1"/>
    <body pos="0 0 0.2"><freejoint/><geom type="box" size="0.1 0.1 0.1" rgba="0.9 0.2 0.1 1"/></body>
    <camera name="view" pos="0 -1 0.6" xyaxes="1 0 0 0 0.5 1"/>
  </worldbody>
</mujoco>
"""


def numpy_check() -> str:
    return f"numpy {np.__version__}"


def mujoco_check() -> str:
    import mujoco

    m = mujoco.MjModel.from_xml_string(MJCF)
    d = mujoco.MjData(m)
    z0 = float(d.qpos[2])
    for _ in range(50):
        mujoco.mj_step(m, d)
    if not float(d.qpos[2]) < z0:
        raise RuntimeError("a falling box did not fall in 50 steps")
    return f"mujoco {mujoco.__version__}: stepped"


def egl_check() -> str:
    """A frame rendered through MuJoCo's GL backend (MUJOCO_GL, default egl: Mesa on the CPU)."""
    import os

    import mujoco

    m = mujoco.MjModel.from_xml_string(MJCF)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    renderer = mujoco.Renderer(m, 64, 64)
    try:
        renderer.update_scene(d, camera="view")
        frame = renderer.render()
        gl = gl_strings()
    finally:
        renderer.close()
    if frame.shape != (64, 64, 3) or float(frame.std()) < 1.0:
        raise RuntimeError(f"the rendered frame is blank (pixel std {float(frame.std()):.2f})")
    return f"{os.environ.get('MUJOCO_GL', '?')}: a 64x64 frame rendered, not blank; {gl}"


def gl_strings() -> str:
    """The GL renderer and version of the current context (Mesa names itself in the version)."""
    try:
        from OpenGL import GL

        renderer = GL.glGetString(GL.GL_RENDERER).decode()
        version = GL.glGetString(GL.GL_VERSION).decode()
        return f"{renderer}, OpenGL {version}"
    except Exception as e:  # the frame decides the check; the strings are only reported
        return f"GL strings unavailable ({type(e).__name__})"


def sapien_check() -> str:
    import sapien

    scene = sapien.Scene()
    builder = scene.create_actor_builder()
    builder.add_box_collision(half_size=[0.1, 0.1, 0.1])
    box = builder.build(name="box")
    box.set_pose(sapien.Pose([0, 0, 1]))
    for _ in range(50):
        scene.step()
    if not box.get_pose().p[2] < 1.0:
        raise RuntimeError("a falling box did not fall in 50 steps")
    return f"sapien {sapien.__version__}: stepped"


def pinocchio_check() -> str:
    import pinocchio

    return f"pinocchio {pinocchio.__version__}"
