"""A small objects fragment in the form harness/sim/mjcf.rs writes one (a light, the floor, the
camera, bodies whose joints and geoms are named after them, an equality section), whose numbers a
test can change as two trials of one scene differ."""


def fragment(
    x: float = 0.5,
    rgba: str = "0.8 0.2 0.2 1",
    paint: str = "0.5 0.5 0.5 1",
    distractor: bool = False,
    attach: bool = False,
) -> str:
    """A cabinet at ``x`` with a hinged door, a free mug, and as asked a distractor ball and an
    (inactive) weld of the mug to the cabinet, as the cloth's attachments are. ``paint`` is a
    material's colour: a number the edit does not copy."""
    ball = '<body name="ball" pos="0.7 -0.2 0.03"><geom name="ball_g0" type="sphere" size="0.03"/></body>'
    weld = '<connect name="attach_0" body1="cabinet" body2="mug" anchor="0 0 0" active="false"/>'
    return f"""<mujoco model="flowbench">
<asset><material name="paint" rgba="{paint}"/></asset>
<worldbody>
<light name="key" pos="0 0 2" dir="0 0 -1" directional="true" castshadow="false" diffuse="0.5 0.5 0.5"/>
<geom name="floor" type="plane" pos="0 0 0" size="4 4 0.1" rgba="0.3 0.3 0.3 1" group="0"/>
<camera name="view" pos="-0.3 0.3 1.1" xyaxes="0 -1 0 0.7 0 0.7" fovy="56"/>
<body name="cabinet" pos="{x} 0 0.2">
<geom name="cabinet_g0" type="box" size="0.1 0.1 0.2" rgba="{rgba}" material="paint"/>
<body name="door" pos="0 -0.1 0">
<joint name="door_hinge" type="hinge" axis="0 0 1" pos="0 0 0" range="0 1.6" limited="true" damping="0.5" frictionloss="0.2"
 armature="0.01"/>
<geom name="door_g0" type="box" size="0.1 0.01 0.2" rgba="0.5 0.5 0.5 1" mass="0.5"/>
</body>
</body>
<body name="mug" pos="0.6 0.25 0.05">
<freejoint name="mug_free"/><geom name="mug_g0" type="cylinder" size="0.04 0.05" mass="0.25"/>
</body>
{ball if distractor else ""}
</worldbody>
<equality>
{weld if attach else ""}
</equality>
</mujoco>
"""
