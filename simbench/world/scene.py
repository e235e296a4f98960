"""Scene composition: robot + table + bin + lights + a scene's objects, as one MuJoCo model.

A *scene* is a fixed object set drawn from (suite, track, scene index); its model is built
once and reused by every trial, which only re-lays the objects out (``layout.py``). The model
is composed with ``mujoco.MjSpec`` starting from the robot's MJCF (``simbench/assets/robot/``), so the
robot's names (``joint1``… ``tcp``, ``wrist``) stay unprefixed and objects are ``obj0``….

Geom groups follow docs/ARCHITECTURE.md: 0 static scene, 1 visuals, 2 transparent visuals,
3 collision-only.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from simbench.world import robot
from simbench.world.objects import FAMILIES, ObjectAsset, add_object_to_spec, make_object
from simbench.world.suite import Suite, TrackConfig, stable_seed

# Parking area for objects that are not in play (picked into the bin and removed, or lost):
# on the floor behind the robot, far from the arm's reach and the camera's view.
PARK_ORIGIN = np.array([-1.2, -1.0])
PARK_SPACING = 0.25


def park_position(index: int, z: float) -> np.ndarray:
    """Parking spot of object ``index`` at height ``z``: a row on the floor behind the robot,
    ``PARK_SPACING`` apart, where objects wait out of reach of the arm and the camera."""
    return np.array([PARK_ORIGIN[0], PARK_ORIGIN[1] + PARK_SPACING * index, z])


ROLLING_FRICTION = 2e-4  # m, see _add_rolling_resistance
CONTACT_TIMECONST = 0.008  # s; >= 2 timesteps (2 ms) keeps the contact stable


@dataclass(frozen=True)
class SceneObject:
    """What the harness knows about one object (no MuJoCo handles)."""

    index: int
    name: str  # body name in the model, "obj<index>"
    family: str
    material: str  # "general" | "glossy" | "transparent"
    mass: float
    radius: float  # horizontal bounding-circle radius of the visual mesh (m)
    params: dict = field(default_factory=dict)


@dataclass
class SceneInfo:
    """Index bookkeeping for one compiled scene model."""

    suite: str
    track: str
    scene: int
    objects: list[SceneObject]
    body_ids: np.ndarray  # (N,) body id of each object
    qpos_adr: np.ndarray  # (N,) start of each object's free-joint qpos (pos 3 + quat 4)
    dof_adr: np.ndarray  # (N,) start of each object's free-joint dofs (lin 3 + ang 3)
    geom_object: np.ndarray  # (ngeom,) object index of each geom, -1 for non-object geoms
    bin_geom_ids: np.ndarray
    table_geom_id: int
    table_height: float = 0.0

    @property
    def object_kinds(self) -> tuple[str, ...]:
        return tuple(o.material for o in self.objects)

    def park_position(self, index: int) -> np.ndarray:
        """Where object ``index`` rests when out of play (floor, behind the robot)."""
        return park_position(index, 0.0)


@dataclass
class SceneModel:
    model: mujoco.MjModel
    spec: mujoco.MjSpec
    info: SceneInfo
    assets: list[ObjectAsset]


def scene_assets(suite: Suite, track: str, scene: int) -> list[ObjectAsset]:
    """The object set of a scene: a pure function of (suite, track, scene index)."""
    cfg: TrackConfig = suite.track(track)
    rng = np.random.default_rng(stable_seed(suite.name, track, scene, "objects"))
    n = cfg.n_objects(scene, rng)
    kinds = sorted(cfg.materials)
    probs = np.array([cfg.materials[k] for k in kinds], dtype=float)
    probs /= probs.sum()
    if cfg.mesh_folder:
        from simbench.world.mesh_folder import load_mesh_folder

        pool = load_mesh_folder(cfg.mesh_folder)
        if not pool:
            raise ValueError(f"mesh folder {cfg.mesh_folder!r} holds no OBJ/STL meshes")
    families = cfg.families or FAMILIES
    assets = []
    for i in range(n):
        kind = str(rng.choice(kinds, p=probs))
        if cfg.mesh_folder:
            assets.append(_user_asset(pool[int(rng.integers(len(pool)))], kind, rng, i))
        else:
            family = str(rng.choice(families))
            assets.append(make_object(family, kind, rng, name=f"obj{i}"))
    return assets


def _user_asset(template: ObjectAsset, kind: str, rng: np.random.Generator, i: int) -> ObjectAsset:
    """A user mesh made of this scene's material (mass = volume x density, capped)."""
    from dataclasses import replace

    from simbench.world.materials import sample_material
    from simbench.world.objects import with_material

    return replace(with_material(template, sample_material(kind, rng, template.family)), name=f"obj{i}")


def build_scene(suite: Suite, track: str, scene: int) -> SceneModel:
    """Compile the model of one scene (robot, table, bin, lights, objects parked)."""
    assets = scene_assets(suite, track, scene)
    spec = robot.robot_spec()
    spec.modelname = f"simbench_{suite.name}_{track}_{scene}"
    _add_environment(spec, suite)
    for i, asset in enumerate(assets):
        park = park_position(i, -suite.table.legs_height + 0.2)
        body = add_object_to_spec(spec, asset, body_name=f"obj{i}", pos=park, quat=np.array([1.0, 0, 0, 0]))
        _add_rolling_resistance(body)
    model = spec.compile()
    info = _scene_info(model, suite, track, scene, assets)
    return SceneModel(model=model, spec=spec, info=info, assets=assets)


def _add_rolling_resistance(body: mujoco.MjsBody) -> None:
    """Give an object's collision geoms rolling friction (condim 6).

    Without it a lying can or a bowl on its rim rolls or wobbles for ever on a perfect
    plane. 2e-4 m of rolling friction (torque = 2e-4 m × normal force) is a rolling-resistance
    coefficient of ~0.005 at a 4 cm radius: hard plastic/glass on a wooden table.
    """
    for geom in body.geoms:
        if geom.group == 3:
            geom.condim = 6
            geom.friction = [geom.friction[0], geom.friction[1], ROLLING_FRICTION]
            # Stiffer than MuJoCo's default 0.02 s time constant: thin vessel walls wedged
            # into each other (a glass fallen into a glass) otherwise sink several mm.
            geom.solref = [CONTACT_TIMECONST, 1.0]


def _add_environment(spec: mujoco.MjSpec, suite: Suite) -> None:
    """Floor, table, bin, lights, sky, and offscreen buffer size."""
    vis = spec.visual
    vis.global_.offwidth = max(vis.global_.offwidth, suite.camera.width)
    vis.global_.offheight = max(vis.global_.offheight, suite.camera.height)
    vis.quality.shadowsize = 2048  # 4096 doubles the software-GL render time for no visible gain at 640x480
    # A dim headlight: the scene is lit by its own lamps, so speculars come from them.
    vis.headlight.ambient = [0.25, 0.25, 0.25]
    vis.headlight.diffuse = [0.35, 0.35, 0.35]
    vis.headlight.specular = [0.1, 0.1, 0.1]

    sky = spec.add_texture(name="sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
                           builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
                           rgb1=[0.75, 0.8, 0.85], rgb2=[0.35, 0.38, 0.42], width=256, height=256)
    del sky
    # A faint checker on the table top: glass objects read as glass because the pattern
    # shows through them, and RGB detectors get texture to work with.
    spec.add_texture(name="tabletop", type=mujoco.mjtTexture.mjTEXTURE_2D,
                     builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
                     rgb1=[0.80, 0.76, 0.70], rgb2=[0.70, 0.66, 0.60], width=512, height=512)
    table_mat = spec.add_material(name="tabletop", texrepeat=[12, 12], specular=0.1, shininess=0.1)
    table_mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "tabletop"
    spec.add_material(name="floor", rgba=[0.45, 0.45, 0.47, 1], specular=0.05)
    spec.add_material(name="bin", rgba=[0.20, 0.35, 0.60, 1], specular=0.2, shininess=0.3)

    world = spec.worldbody
    t = suite.table
    world.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3, 3, 0.1],
                   pos=[0, 0, -t.legs_height], material="floor", group=0)
    world.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_BOX,
                   size=[t.size[0] / 2, t.size[1] / 2, t.thickness / 2],
                   pos=[t.center[0], t.center[1], -t.thickness / 2], material="tabletop", group=0,
                   friction=[0.6, 0.005, 0.0001])
    b = suite.bin
    bx, by = b.center
    hx, hy = b.inner_size[0] / 2, b.inner_size[1] / 2
    w, h = b.wall_thickness, b.wall_height
    parts = {
        "bin_bottom": ([bx, by, w / 2], [hx + w, hy + w, w / 2]),
        "bin_wall_xn": ([bx - hx - w / 2, by, h / 2], [w / 2, hy + w, h / 2]),
        "bin_wall_xp": ([bx + hx + w / 2, by, h / 2], [w / 2, hy + w, h / 2]),
        "bin_wall_yn": ([bx, by - hy - w / 2, h / 2], [hx, w / 2, h / 2]),
        "bin_wall_yp": ([bx, by + hy + w / 2, h / 2], [hx, w / 2, h / 2]),
    }
    for name, (pos, size) in parts.items():
        world.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX, pos=pos, size=size,
                       material="bin", group=0)
    # Key light above and in front (casts the shadows), a fill from the side, so glossy
    # objects show highlights that are not all in one place.
    world.add_light(name="key", pos=[0.9, -0.6, 1.6], dir=[-0.4, 0.35, -1.0],
                    diffuse=[0.75, 0.75, 0.72], specular=[0.6, 0.6, 0.6], castshadow=True)
    world.add_light(name="fill", pos=[0.2, 0.9, 1.2], dir=[0.2, -0.6, -1.0],
                    diffuse=[0.35, 0.36, 0.4], specular=[0.3, 0.3, 0.3], castshadow=False)


def _scene_info(model: mujoco.MjModel, suite: Suite, track: str, scene: int,
                assets: list[ObjectAsset]) -> SceneInfo:
    objects, body_ids, qpos_adr, dof_adr = [], [], [], []
    geom_object = np.full(model.ngeom, -1, dtype=np.int32)
    for i, a in enumerate(assets):
        bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"obj{i}")
        jid = model.body_jntadr[bid]
        body_ids.append(bid)
        qpos_adr.append(model.jnt_qposadr[jid])
        dof_adr.append(model.jnt_dofadr[jid])
        geom_object[model.geom_bodyid == bid] = i
        radius = float(np.max(np.linalg.norm(a.visual.vertices[:, :2], axis=1)))
        objects.append(SceneObject(index=i, name=f"obj{i}", family=a.family, material=a.material.kind,
                                   mass=float(a.mass), radius=radius, params=dict(a.params)))
    bin_ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n)
               for n in ("bin_bottom", "bin_wall_xn", "bin_wall_xp", "bin_wall_yn", "bin_wall_yp")]
    return SceneInfo(
        suite=suite.name, track=track, scene=scene, objects=objects,
        body_ids=np.array(body_ids, dtype=np.int32), qpos_adr=np.array(qpos_adr, dtype=np.int32),
        dof_adr=np.array(dof_adr, dtype=np.int32), geom_object=geom_object,
        bin_geom_ids=np.array(bin_ids, dtype=np.int32),
        table_geom_id=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "table"),
    )
