"""A robot description (URDF or SDFormat) made ready for exploration,
without Drake.

:func:`prepare_description` reads a ``.urdf`` or an ``.sdf`` file (one
``<model>``, no nested models) and writes the text Drake then parses, each
change reported in one line (``PreparedArm.notes``):

- only the subtree below ``base_link`` is kept (Drake welds that link to
  the world), and every joint not on the chain from ``base_link`` to
  ``tip_link`` becomes ``fixed`` at its zero position (fingers, a
  gripper);
- every ``<collision>`` is dropped: the probe, added by the arm loader, is
  the only geometry that touches anything;
- every ``<transmission>`` is dropped (an SDFormat chain joint gets the
  effort limit 0, for which Drake adds no actuator): the loader adds one
  actuator per chain joint, with the effort limit the file states;
- SDFormat only: a joint to the world is dropped (the loader welds
  ``base_link`` at ``robot.base_pose``), and so are Gazebo's plugins and
  sensors;
- visual meshes Drake cannot show are converted: an STL to an OBJ with
  libigl (cached); a mesh Drake cannot read (COLLADA, or a missing file) is
  replaced by the link's collision mesh, converted the same way, or by its
  collision boxes, cylinders and spheres, or dropped when it has none;
- an inertia whose principal moments break the triangle inequality (Drake
  warns and its contact solver may misbehave) has its two smaller moments
  raised to meet it; a link with a negative mass is refused.

Package URLs (``package://NAME/...``, and SDFormat's ``model://NAME/...``)
resolve through ``packages``, a map
from package name to folder; :func:`installed_packages` gives the installed
description packages (``example-robot-data``).
"""

from __future__ import annotations

import dataclasses as dc
import hashlib
import importlib.metadata
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

__all__ = [
    "DescriptionError",
    "PreparedArm",
    "installed_packages",
    "mesh_cache_dir",
    "prepare_description",
    "prepare_robot",
    "resolve_url",
]

MOVABLE = ("revolute", "continuous", "prismatic")
MIN_CHAIN_JOINTS = 3


class DescriptionError(ValueError):
    """A description that cannot be used, named by its scenario field."""


@dc.dataclass(frozen=True)
class PreparedArm:
    """The text Drake parses and what was read from the file."""

    # The prepared description, and its format for Drake's parser.
    text: str
    format: str
    # The movable joints from base_link to tip_link, in that order.
    chain: tuple[str, ...]
    # Effort limit [N m or N] of each chain joint, from the file.
    effort_limits: tuple[float, ...]
    # One line for each change made to the file.
    notes: tuple[str, ...]


def mesh_cache_dir() -> Path:
    """Where converted visual meshes are kept between runs."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "drake_tactile" / "meshes"


def installed_packages() -> dict[str, Path]:
    """Robot description packages installed with pip: ``example-robot-data``
    (its URLs read ``package://example-robot-data/...``)."""
    packages = {}
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        return packages
    share = Path(dist.locate_file("cmeel.prefix/share/example-robot-data"))
    if share.is_dir():
        packages["example-robot-data"] = share
    return packages


def resolve_url(url: str, packages: dict[str, Path], base_dir: Path) -> Path:
    """The file a model URL or path names (``package://``, ``model://``,
    ``file://``, a path relative to ``base_dir``). Raises DescriptionError naming it."""
    text = str(url)
    scheme = next((s for s in ("package://", "model://") if text.startswith(s)), None)
    if scheme is not None:
        name, _, rest = text.removeprefix(scheme).partition("/")
        if name not in packages:
            known = ", ".join(sorted(packages)) or "none installed"
            raise DescriptionError(
                f"unknown package '{name}' in {text} (known: {known}; "
                "example-robot-data comes with `pip install -e '.[robots]'`)"
            )
        return packages[name] / rest
    if text.startswith("file://"):
        return Path(text.removeprefix("file://"))
    path = Path(text)
    return path if path.is_absolute() else base_dir / path


class _Urdf:
    """Where a URDF keeps what the preparation reads and changes."""

    name = "urdf"
    effort_tag = "<limit effort=...>"

    @staticmethod
    def model(root: ET.Element) -> ET.Element:
        return root

    @staticmethod
    def parent(joint: ET.Element) -> str:
        return joint.find("parent").get("link")

    @staticmethod
    def child(joint: ET.Element) -> str:
        return joint.find("child").get("link")

    @staticmethod
    def effort(joint: ET.Element) -> float:
        limit = joint.find("limit")
        return 0.0 if limit is None else float(limit.get("effort", "0"))

    @staticmethod
    def no_actuator(joint: ET.Element) -> None:
        """Drake adds no actuator without a ``<transmission>``."""

    @staticmethod
    def make_fixed(joint: ET.Element) -> None:
        joint.set("type", "fixed")
        for tag in ("limit", "axis", "mimic", "dynamics", "safety_controller"):
            for node in joint.findall(tag):
                joint.remove(node)

    @staticmethod
    def mesh_url(mesh: ET.Element) -> str:
        return mesh.get("filename", "")

    @staticmethod
    def set_mesh_url(mesh: ET.Element, url: str) -> None:
        mesh.set("filename", url)

    @staticmethod
    def shown_primitive(link: ET.Element, collision: ET.Element) -> None:
        shown = ET.SubElement(link, "visual")
        shown.extend(list(collision))

    @staticmethod
    def mass(inertial: ET.Element) -> float:
        node = inertial.find("mass")
        return 0.0 if node is None else float(node.get("value", "0"))

    @staticmethod
    def inertia(node: ET.Element, key: str) -> float:
        return float(node.get(key, "0"))

    @staticmethod
    def set_inertia(node: ET.Element, key: str, value: float) -> None:
        node.set(key, f"{value:.12g}")

    @staticmethod
    def tidy(model: ET.Element, notes: list[str]) -> None:
        """Drops what Drake ignores with a warning each (ROS controller
        settings, Gazebo tags) and the transmissions."""
        for joint in model.findall("joint"):
            for tag in ("safety_controller", "calibration"):
                for node in joint.findall(tag):
                    joint.remove(node)
        for node in model.findall("gazebo"):
            model.remove(node)
        for link in model.findall("link"):
            link.attrib.pop("type", None)  # the PR2's sensor links say type="laser"
        transmissions = model.findall("transmission")
        for node in transmissions:
            model.remove(node)
        if transmissions:
            notes.append(
                f"dropped {len(transmissions)} <transmission> element(s): one "
                "actuator per chain joint instead, with the file's effort limits"
            )


def _text(node: ET.Element | None, default: str = "0") -> str:
    return default if node is None or node.text is None else node.text.strip()


class _Sdf(_Urdf):
    """Where an SDFormat file keeps the same: one ``<model>``, joints with
    ``<parent>``/``<child>`` elements and ``<axis><limit><effort>``."""

    name = "sdf"
    effort_tag = "<axis><limit><effort>"

    @staticmethod
    def model(root: ET.Element) -> ET.Element:
        models = root.findall("model")
        if len(models) != 1 or models[0].find("model") is not None:
            raise DescriptionError(
                "robot.model: an SDFormat arm must be one <model> without "
                f"nested models (found {len(models)} at the top)"
            )
        return models[0]

    @staticmethod
    def parent(joint: ET.Element) -> str:
        return _text(joint.find("parent"), "")

    @staticmethod
    def child(joint: ET.Element) -> str:
        return _text(joint.find("child"), "")

    @staticmethod
    def effort(joint: ET.Element) -> float:
        # SDFormat's default effort, -1, means "no limit".
        return float(_text(joint.find("axis/limit/effort"), "-1"))

    @staticmethod
    def no_actuator(joint: ET.Element) -> None:
        """Drake's SDFormat parser adds an actuator to every joint whose
        effort limit is not 0; the loader adds its own instead."""
        limit = joint.find("axis/limit")
        if limit is None:
            axis = joint.find("axis")
            if axis is None:
                axis = ET.SubElement(joint, "axis")
            limit = ET.SubElement(axis, "limit")
        effort = limit.find("effort")
        if effort is None:
            effort = ET.SubElement(limit, "effort")
        effort.text = "0"

    @staticmethod
    def make_fixed(joint: ET.Element) -> None:
        joint.set("type", "fixed")
        for tag in ("axis", "axis2", "physics"):
            for node in joint.findall(tag):
                joint.remove(node)

    @staticmethod
    def mesh_url(mesh: ET.Element) -> str:
        return _text(mesh.find("uri"), "")

    @staticmethod
    def set_mesh_url(mesh: ET.Element, url: str) -> None:
        node = mesh.find("uri")
        if node is None:
            node = ET.SubElement(mesh, "uri")
        node.text = url

    @staticmethod
    def shown_primitive(link: ET.Element, collision: ET.Element) -> None:
        shown = ET.SubElement(
            link, "visual", name=f"{collision.get('name', 'collision')}_shown"
        )
        shown.extend(c for c in collision if c.tag in ("pose", "geometry"))

    @staticmethod
    def mass(inertial: ET.Element) -> float:
        return float(_text(inertial.find("mass"), "0"))

    @staticmethod
    def inertia(node: ET.Element, key: str) -> float:
        return float(_text(node.find(key), "0"))

    @staticmethod
    def set_inertia(node: ET.Element, key: str, value: float) -> None:
        child = node.find(key)
        if child is None:
            child = ET.SubElement(node, key)
        child.text = f"{value:.12g}"

    @staticmethod
    def tidy(model: ET.Element, notes: list[str]) -> None:
        """Drops plugins and sensors (Gazebo's; Drake warns on each) and a
        joint to the world (the loader welds base_link at base_pose)."""
        for parent in [model, *model.findall("link")]:
            for tag in ("plugin", "sensor"):
                for node in parent.findall(tag):
                    parent.remove(node)
        to_world = [
            j
            for j in model.findall("joint")
            if "world" in (_Sdf.parent(j), _Sdf.child(j))
        ]
        for joint in to_world:
            model.remove(joint)
        if to_world:
            notes.append(
                f"dropped the joint '{to_world[0].get('name')}' to the world: "
                "robot.base_link is welded at robot.base_pose"
            )


_FORMATS = {".urdf": _Urdf, ".sdf": _Sdf}


def _subtree(fmt, links: set[str], joints: list[ET.Element], root: str) -> set[str]:
    children: dict[str, list[str]] = {}
    for joint in joints:
        children.setdefault(fmt.parent(joint), []).append(fmt.child(joint))
    keep, todo = set(), [root]
    while todo:
        link = todo.pop()
        keep.add(link)
        todo.extend(children.get(link, []))
    return keep & links


def _chain(fmt, joints: list[ET.Element], base: str, tip: str) -> list[ET.Element]:
    """The joints from ``base`` down to ``tip`` (all types), base first;
    ``tip`` must lie in ``base``'s subtree."""
    parent_joint = {fmt.child(j): j for j in joints}
    chain, link = [], tip
    while link != base:
        chain.append(parent_joint[link])
        link = fmt.parent(chain[-1])
    return chain[::-1]


def _fixed_inertia(fmt, link: ET.Element, notes: list[str]) -> None:
    inertial = link.find("inertial")
    if inertial is None:
        return
    if fmt.mass(inertial) < 0.0:
        raise DescriptionError(
            f"robot.model: link '{link.get('name')}' has a negative mass"
        )
    node = inertial.find("inertia")
    if node is None:
        return
    keys = ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")
    ixx, iyy, izz, ixy, ixz, iyz = (fmt.inertia(node, k) for k in keys)
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    moments, axes = np.linalg.eigh(inertia)
    tol = 1e-12 * max(1e-12, float(np.max(np.abs(moments))))
    if moments[0] > -tol and moments[0] + moments[1] >= moments[2] - tol:
        return
    # Raise the two smaller moments to meet I1 + I2 >= I3, keeping the axes.
    low = max(0.0, float(moments[0]))
    shift = max(0.0, 0.5 * (moments[2] - low - moments[1])) * (1 + 1e-9)
    fixed = np.array([low + shift, moments[1] + shift, moments[2]])
    new = axes @ np.diag(fixed) @ axes.T
    for key, value in zip(
        keys,
        (new[0, 0], new[1, 1], new[2, 2], new[0, 1], new[0, 2], new[1, 2]),
        strict=True,
    ):
        fmt.set_inertia(node, key, float(value))
    notes.append(
        f"link '{link.get('name')}': principal moments {np.round(moments, 6).tolist()} "
        f"broke the triangle inequality; the two smaller raised by {shift:.3g}"
    )


def _obj_copy(source: Path, cache_dir: Path) -> Path:
    """``source`` (STL or OBJ) as an OBJ in ``cache_dir`` (libigl), reused
    when the same file was converted before."""
    import igl

    digest = hashlib.sha1(str(source.resolve()).encode()).hexdigest()[:10]
    target = cache_dir / f"{source.stem}_{digest}.obj"
    if not target.exists():
        V, F = igl.read_triangle_mesh(str(source))
        cache_dir.mkdir(parents=True, exist_ok=True)
        tmp = target.with_suffix(".tmp.obj")
        igl.writeOBJ(str(tmp), V, F)
        tmp.replace(target)
    return target


PRIMITIVES = ("box", "cylinder", "sphere")


def _visuals(fmt, link, collisions, packages, base_dir, cache_dir, counts) -> None:
    """Makes the link's visuals ones Drake shows (the module docstring);
    ``collisions`` are the link's ``<collision>`` elements, already removed
    from it."""
    collision_meshes = [
        resolve_url(fmt.mesh_url(m), packages, base_dir)
        for m in (c.find("geometry/mesh") for c in collisions)
        if m is not None
    ]
    primitives = [
        c
        for c in collisions
        if any(c.find(f"geometry/{kind}") is not None for kind in PRIMITIVES)
    ]
    for visual in list(link.findall("visual")):
        mesh = visual.find("geometry/mesh")
        if mesh is None:
            continue
        source = resolve_url(fmt.mesh_url(mesh), packages, base_dir)
        suffix = source.suffix.lower()
        if source.is_file() and suffix == ".obj":
            fmt.set_mesh_url(mesh, source.resolve().as_uri())
            continue
        if source.is_file() and suffix == ".stl":
            fmt.set_mesh_url(mesh, _obj_copy(source, cache_dir).resolve().as_uri())
            counts["converted"] += 1
            continue
        fallback = next(
            (
                p
                for p in collision_meshes
                if p.is_file() and p.suffix.lower() in (".stl", ".obj")
            ),
            None,
        )
        if fallback is None:
            link.remove(visual)
            if primitives:  # the collision boxes, cylinders and spheres
                for collision in primitives:
                    fmt.shown_primitive(link, collision)
                counts["primitives"] += 1
            else:
                counts["dropped"] += 1
            continue
        fmt.set_mesh_url(mesh, _obj_copy(fallback, cache_dir).resolve().as_uri())
        counts["replaced"] += 1


def prepare_robot(robot, base_dir: Path, cache_dir: Path | None):
    """(the model's path, :func:`prepare_description` of it) for a scenario's
    ``robot`` section (kind "arm"), its model resolved against the installed
    description packages and ``base_dir``."""
    packages = installed_packages()
    path = resolve_url(robot.model, packages, Path(base_dir))
    prepared = prepare_description(
        path,
        base_link=robot.base_link,
        tip_link=robot.tip_link,
        joints=robot.joints,
        packages=packages,
        cache_dir=cache_dir,
    )
    return path, prepared


def prepare_description(
    path: Path,
    *,
    base_link: str,
    tip_link: str,
    joints: list[str] | None = None,
    packages: dict[str, Path],
    cache_dir: Path | None,
    keep_movable: tuple[str, ...] = (),
) -> PreparedArm:
    """Reads the URDF or SDFormat file at ``path`` and prepares it (the
    module docstring).

    ``joints`` (optional) names the controlled joints; by default every
    movable joint of the chain. With ``cache_dir`` None the visual meshes
    are left as they are (a check of the description only).
    ``keep_movable`` names joints off the chain that stay movable, for a
    robot module that holds or welds them itself (the PR2's torso, head and
    left arm). Raises DescriptionError with one line naming the scenario
    field at fault.
    """
    path = Path(path)
    if not path.is_file():
        raise DescriptionError(f"robot.model: file not found: {path}")
    fmt = _FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise DescriptionError(
            f"robot.model: {path.name} is neither a .urdf nor an .sdf file"
        )
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as e:
        raise DescriptionError(
            f"robot.model: {path.name} is not valid XML ({e})"
        ) from None
    model = fmt.model(root)
    notes: list[str] = []
    fmt.tidy(model, notes)
    links = {link.get("name"): link for link in model.findall("link")}
    all_joints = model.findall("joint")
    for field, name in (("base_link", base_link), ("tip_link", tip_link)):
        if name not in links:
            raise DescriptionError(
                f"robot.{field} '{name}' is not a link of {path.name}"
            )
    keep = _subtree(fmt, set(links), all_joints, base_link)
    if tip_link not in keep:
        raise DescriptionError(
            f"robot.tip_link '{tip_link}' is not downstream of robot.base_link "
            f"'{base_link}'"
        )
    dropped = sorted(set(links) - keep)
    for name in dropped:
        model.remove(links[name])

    def inside(joint) -> bool:
        return fmt.child(joint) in keep and fmt.parent(joint) in keep

    for joint in all_joints:
        if not inside(joint):
            model.remove(joint)
    if dropped:
        more = ", ..." if len(dropped) > 4 else ""
        notes.append(
            f"kept the links below robot.base_link '{base_link}'; dropped "
            f"{len(dropped)} ({', '.join(dropped[:4])}{more})"
        )
    kept_joints = [j for j in all_joints if inside(j)]
    chain = [
        j
        for j in _chain(fmt, kept_joints, base_link, tip_link)
        if j.get("type") in MOVABLE
    ]
    names = [j.get("name") for j in chain]
    if joints is not None:
        unknown = [n for n in joints if n not in names]
        if unknown:
            raise DescriptionError(
                f"robot.joints {unknown} are not movable joints between "
                f"robot.base_link '{base_link}' and robot.tip_link '{tip_link}'"
            )
        chain = [j for j in chain if j.get("name") in joints]
        names = [j.get("name") for j in chain]
    if len(chain) < MIN_CHAIN_JOINTS:
        raise DescriptionError(
            f"the chain from robot.base_link '{base_link}' to robot.tip_link "
            f"'{tip_link}' has {len(chain)} movable joint(s); at least "
            f"{MIN_CHAIN_JOINTS} are needed"
        )
    movable = {j.get("name") for j in kept_joints if j.get("type") in MOVABLE}
    missing = [n for n in keep_movable if n not in movable]
    if missing:
        raise DescriptionError(
            f"robot.model: {path.name} has no movable joint(s) {', '.join(missing)} "
            f"below robot.base_link '{base_link}'"
        )
    welded = [
        j.get("name")
        for j in kept_joints
        if j.get("name") not in names
        and j.get("name") not in keep_movable
        and j.get("type") != "fixed"
    ]
    for joint in kept_joints:
        if joint.get("name") in welded:
            fmt.make_fixed(joint)
    if welded:
        notes.append(
            f"welded {len(welded)} joint(s) off the chain at zero: {', '.join(welded)}"
        )
    efforts = []
    for joint in chain:
        effort = fmt.effort(joint)
        if not effort > 0.0:
            raise DescriptionError(
                f"robot.model: joint '{joint.get('name')}' states no effort limit "
                f"({fmt.effort_tag}), which its actuator needs"
            )
        efforts.append(effort)
        fmt.no_actuator(joint)
    counts = {"converted": 0, "replaced": 0, "primitives": 0, "dropped": 0}
    n_collisions = 0
    for link in model.findall("link"):
        collisions = link.findall("collision")
        for node in collisions:
            link.remove(node)
        n_collisions += len(collisions)
        if cache_dir is not None:
            _visuals(
                fmt, link, collisions, packages, path.parent, Path(cache_dir), counts
            )
        _fixed_inertia(fmt, link, notes)
    if n_collisions:
        notes.append(
            f"dropped the robot's {n_collisions} collision geometries: only the "
            "probe touches"
        )
    if any(counts.values()):
        notes.append(
            f"visual meshes: {counts['converted']} STL converted to OBJ, "
            f"{counts['replaced']} that Drake cannot read replaced by the link's "
            f"collision mesh, {counts['primitives']} by its collision shapes, "
            f"{counts['dropped']} dropped"
        )
    return PreparedArm(
        text=ET.tostring(root, encoding="unicode"),
        format=fmt.name,
        chain=tuple(names),
        effort_limits=tuple(efforts),
        notes=tuple(notes),
    )
