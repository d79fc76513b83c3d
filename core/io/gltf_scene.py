"""The scene graph of a glTF document, expanded with bounds: which meshes are placed where, under which names.

:func:`named_instances` lists every placed mesh (a node with two parents places its meshes twice) with its world
matrix and a unique group name. The graph is checked before it is expanded (:func:`check_hierarchy`): a cycle, a
hierarchy deeper than :data:`~core.limits.MAX_GRAPH_DEPTH`, or a DAG whose paths multiply beyond
:func:`~core.limits.max_node_visits` is one clear error, and so is a scene placing more triangles than
:func:`~core.limits.max_instanced_faces` (:func:`check_instanced_faces`, from the accessors' declared counts,
before any buffer is read). Unique naming is linear in the number of instances.
"""

from __future__ import annotations

import numpy as np

from core.errors import MeshError
from core.io.gltf_document import GltfDocument
from core.limits import MAX_GRAPH_DEPTH, brief, brief_text, max_instanced_faces, max_node_visits


def _vector(d: GltfDocument, node: dict, key: str, size: int, default) -> np.ndarray:
    """A node's ``translation`` / ``rotation`` / ``scale`` / ``matrix``: ``size`` finite numbers."""
    value = node.get(key, default)
    try:
        out = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        out = None
    if out is None or out.shape != (size,) or not np.isfinite(out).all():
        raise d.error(f"a node's {key} must be {size} finite numbers, got {brief(value)}")
    return out


def _node_matrix(d: GltfDocument, node: dict) -> np.ndarray:
    """Local 4x4 transform of a node (``matrix`` is column-major; else translation * rotation * scale)."""
    if "matrix" in node:
        return _vector(d, node, "matrix", 16, None).reshape(4, 4).T
    m = np.eye(4)
    m[:3, 3] = _vector(d, node, "translation", 3, (0.0, 0.0, 0.0))
    if "rotation" not in node and "scale" not in node:  # the common case, kept cheap for scenes of many nodes
        return m
    x, y, z, w = _vector(d, node, "rotation", 4, (0.0, 0.0, 0.0, 1.0)).tolist()
    r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    m[:3, :3] = r * _vector(d, node, "scale", 3, (1.0, 1.0, 1.0))[None, :]
    return m


def _scene_roots(d: GltfDocument) -> list:
    scenes = d.doc.get("scenes")
    scene_ref = d.doc.get("scene")
    if scenes:
        if scene_ref is None:
            scene_ref = 0 if isinstance(scenes, list) else next(iter(scenes))
        scene = d.item("scenes", scene_ref)
        roots = scene.get("nodes", []) if isinstance(scene, dict) else None
    else:
        children = {c for ref in d.refs("nodes") for c in d.object("nodes", ref).get("children", [])}
        roots = [ref for ref in d.refs("nodes") if ref not in children]
    if not isinstance(roots, list):
        raise d.error("a scene's nodes must be a list")
    return roots


def _children(d: GltfDocument, node: dict, ref) -> list:
    children = node.get("children", [])
    if not isinstance(children, list):
        raise d.error(f"node {brief(ref)}: children must be a list")
    for c in children:
        d.object("nodes", c)  # a dangling or malformed reference is an error here, before it is used as a key
    return children


def _mesh_refs(node: dict) -> list:
    refs = [node["mesh"]] if "mesh" in node else node.get("meshes", [])
    return list(refs) if isinstance(refs, (list, tuple)) else [refs]


def check_hierarchy(d: GltfDocument, roots: list) -> None:
    """Refuse, before expanding it, a node graph with a cycle, deeper than :data:`~core.limits.MAX_GRAPH_DEPTH`,
    or expanding to more node instances or mesh placements than :func:`~core.limits.max_node_visits` (a DAG
    whose paths multiply): one depth-first pass counting the paths below every node."""
    state: dict = {}  # 1: on the current path, 2: done
    paths: dict = {}  # node instances in the subtree of one instance of the node
    places: dict = {}  # mesh placements in that subtree
    for root in roots:
        node = d.object("nodes", root)
        if state.get(root) == 2:
            continue
        stack = [[root, 0, node, _children(d, node, root)]]
        state[root] = 1
        while stack:
            frame = stack[-1]
            ref, i, node, children = frame
            if i < len(children):
                frame[1] = i + 1
                c = children[i]
                if state.get(c) == 1:
                    raise d.error(f"node {brief(c)} is its own ancestor (cyclic node hierarchy)")
                if c not in state:
                    if len(stack) >= MAX_GRAPH_DEPTH:
                        raise d.error(f"node hierarchy deeper than {MAX_GRAPH_DEPTH} levels")
                    state[c] = 1
                    child = d.object("nodes", c)
                    stack.append([c, 0, child, _children(d, child, c)])
                continue
            stack.pop()
            state[ref] = 2
            paths[ref] = 1 + sum(paths[c] for c in children)
            places[ref] = len(_mesh_refs(node)) + sum(places[c] for c in children)
    limit = max_node_visits()
    total, placed = sum(paths[r] for r in roots), sum(places[r] for r in roots)
    if total > limit or placed > limit:
        what = f"{brief(total, 24)} node instances" if total > limit else f"{brief(placed, 24)} mesh instances"
        raise d.error(f"the node hierarchy expands to {what}, more than the limit of {limit} (nodes shared by "
                      "many parents multiply; GRAPHSEAM_MAX_NODE_VISITS)")


def _mesh_instances(d: GltfDocument) -> list[tuple[object, np.ndarray, str]]:
    """``(mesh ref, world matrix, group name)`` for every placed mesh, in scene order; unplaced meshes last.

    The node graph is expanded path by path (a node with two parents is placed twice), once
    :func:`check_hierarchy` has bounded it."""
    roots = _scene_roots(d)
    check_hierarchy(d, roots)
    out = []
    local: dict = {}  # each node's own matrix, computed once however many paths reach it
    stack = [(ref, np.eye(4)) for ref in reversed(roots)]
    while stack:
        ref, parent = stack.pop()
        node = d.object("nodes", ref)
        if ref not in local:
            local[ref] = _node_matrix(d, node)
        world = parent @ local[ref]
        for m in _mesh_refs(node):
            # Skinned meshes are defined in bind pose: the spec says to ignore the node's own transform.
            matrix = np.eye(4) if "skin" in node else world
            name = node.get("name") or d.object("meshes", m).get("name") or f"mesh{m}"
            out.append((m, matrix, str(name)))
        for c in reversed(node.get("children", [])):
            stack.append((c, world))
    placed = {repr(m) for m, _, _ in out}
    for m in d.refs("meshes"):
        if repr(m) not in placed:
            out.append((m, np.eye(4), str(d.object("meshes", m).get("name") or f"mesh{m}")))
    return out


def _declared_triangles(d: GltfDocument, m) -> int:
    """Triangles mesh ``m`` declares (from its accessors' counts, before reading any buffer)."""
    total = 0
    for prim in d.object("meshes", m).get("primitives") or []:
        if not isinstance(prim, dict) or prim.get("mode", 4) not in (4, 5, 6):
            continue
        ref = prim.get("indices")
        if ref is None:
            ref = (prim.get("attributes") or {}).get("POSITION")
        try:
            count = d.item("accessors", ref).get("count")
        except (MeshError, AttributeError, TypeError):
            continue  # reading the primitive reports it
        if isinstance(count, int) and not isinstance(count, bool):
            total += count // 3 if prim.get("mode", 4) == 4 else max(count - 2, 0)
    return total


def check_instanced_faces(d: GltfDocument, instances) -> None:
    per_mesh: dict = {}
    total = 0
    for m, _, _ in instances:
        key = repr(m)
        if key not in per_mesh:
            per_mesh[key] = _declared_triangles(d, m)
        total += per_mesh[key]
    limit = max_instanced_faces()
    if total > limit:
        raise d.error(f"the scene places {total} triangles ({len(instances)} mesh instance(s)), more than the limit "
                      f"of {limit} (GRAPHSEAM_MAX_FACES; --group takes one mesh)")


def _unique_names(names: list[str]) -> list[str]:
    """``names`` with repeats renamed ``name#2``, ``name#3``... (never colliding with a name already given), in
    time linear in the number of names."""
    taken: set[str] = set()
    next_k: dict[str, int] = {}
    out = []
    for name in names:
        if name in taken:
            base, k = name, next_k.get(name, 2)
            while f"{base}#{k}" in taken:
                k += 1
            name, next_k[base] = f"{base}#{k}", k + 1
        taken.add(name)
        out.append(name)
    return out


def named_instances(d: GltfDocument, group: str | None) -> tuple[list, list[str]]:
    """The mesh instances (see :func:`_mesh_instances`) and their unique group names (repeats get ``#2``, ``#3``
    ...), only those whose name or mesh name is ``group`` when it is given."""
    instances = _mesh_instances(d)
    names = _unique_names([name for _, _, name in instances])
    if group is not None:
        mesh_names = [str(d.object("meshes", m).get("name")) for m, _, _ in instances]
        keep = [i for i in range(len(instances)) if names[i] == group or mesh_names[i] == group]
        if not keep:
            raise d.error(f"no mesh or node named {brief(group)}; meshes are: {brief_text(', '.join(names[:20]))}")
        instances = [instances[i] for i in keep]
        names = [names[i] for i in keep]
    return instances, names
