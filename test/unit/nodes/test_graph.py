"""
Naming the writers of a topic in the controller's two-plants WARN (``nodes/graph.py``), in process.

Discovery can show a publisher before its node's name; rmw then reports ``_NODE_NAME_UNKNOWN_``
in ``_NODE_NAMESPACE_UNKNOWN_``, which the WARN must not print as if it were a node.
"""

from types import SimpleNamespace

from spacemanip_ros.nodes import graph


class FakeGraphNode:
    """The two calls ``other_writers`` makes of a node, answered from a list of writers."""

    def __init__(self, writers: list[tuple[str, str]]) -> None:
        self.writers = writers

    def resolve_topic_name(self, topic: str) -> str:
        return topic if topic.startswith("/") else "/" + topic

    def get_publishers_info_by_topic(self, name: str) -> list:
        return [SimpleNamespace(node_namespace=ns, node_name=n) for ns, n in self.writers]


def test_writers_are_named_by_namespace_and_node():
    assert graph.writer_name("/", "simulator") == "/simulator"
    assert graph.writer_name("/robot2", "simulator") == "/robot2/simulator"
    assert graph.writer_name("_NODE_NAMESPACE_UNKNOWN_", "_NODE_NAME_UNKNOWN_") == \
        "a node not named in the graph yet"


def test_one_writer_is_no_note_and_two_are_named():
    assert graph.other_writers(FakeGraphNode([("/", "simulator")]), "base/odom") == ""
    note = graph.other_writers(FakeGraphNode([("/", "sim_b"), ("/", "sim_a")]), "base/odom")
    assert note.startswith("2 publishers on /base/odom (/sim_a, /sim_b): two plants")
    unnamed = graph.other_writers(FakeGraphNode([
        ("_NODE_NAMESPACE_UNKNOWN_", "_NODE_NAME_UNKNOWN_"), ("/", "probe")]), "/base/odom")
    assert "(/probe, a node not named in the graph yet)" in unnamed
    assert "UNKNOWN" not in unnamed
