"""No node class assigns an attribute that ``rclpy.node.Node`` keeps for itself.

The scene node once stored its publishers in ``self._publishers`` — rclpy's own list of the
node's publishers, which ``destroy_node`` walks — and crashed on every shutdown (``KeyError: 0``,
exit 1). This reads every ``self.<name> = …`` of every Node subclass in the package (AST, no
node started) and compares the names with the attributes a real rclpy Node sets.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

pytest.importorskip("rclpy")

import rclpy
from rclpy.context import Context
from rclpy.node import Node

PACKAGE = Path(__file__).resolve().parents[1] / "adaptive_smc"


def node_classes_assignments() -> dict[str, set[str]]:
    """``{"module.py:Class": {attribute names assigned on self}}`` for classes based on Node."""
    found: dict[str, set[str]] = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        tree = ast.parse(path.read_text(), str(path))
        for cls in (n for n in ast.walk(tree) if isinstance(n, ast.ClassDef)):
            if not any(isinstance(b, ast.Name) and b.id == "Node" for b in cls.bases):
                continue
            names = {target.attr for node in ast.walk(cls)
                     if isinstance(node, (ast.Assign, ast.AnnAssign, ast.AugAssign))
                     for target in (node.targets if isinstance(node, ast.Assign)
                                    else [node.target])
                     if isinstance(target, ast.Attribute)
                     and isinstance(target.value, ast.Name) and target.value.id == "self"}
            found[f"{path.relative_to(PACKAGE)}:{cls.name}"] = names
    return found


def rclpy_node_attributes() -> set[str]:
    context = Context()
    rclpy.init(context=context, args=[])
    try:
        node = Node("attribute_census", context=context)
        try:
            return set(vars(node))
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown(context=context)


def test_the_census_sees_the_node_classes():
    classes = node_classes_assignments()
    assert {"nodes/scene.py:SceneNode", "nodes/controller.py:ControllerNode",
            "nodes/mavlink_bridge.py:MavlinkBridgeNode"} <= set(classes)


def test_no_node_class_overwrites_rclpy_node_attributes():
    own = rclpy_node_attributes()
    assert "_publishers" in own  # the census is of a real Node
    clashes = {cls: sorted(names & own) for cls, names in node_classes_assignments().items()
               if names & own}
    assert not clashes, f"node classes overwrite rclpy.node.Node's attributes: {clashes}"
