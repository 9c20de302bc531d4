"""CommanderPolicy: the one-commander rule fed with the graph's publishers, check by check."""

from __future__ import annotations

from bam_driver.commander_policy import RECOVER_CHECKS, UNKNOWN_NODE_NAME, CommanderPolicy
from bam_msgs_py.health import ERROR, OK

CTRL = ("/", "bam_controller")
ROGUE = ("/", "rogue")


def test_the_expected_commander_alone_is_accepted():
    p = CommanderPolicy("bam_controller")
    assert p.check([CTRL]) == "" and not p.refusing and p.admits()
    assert p.publishers == ["/bam_controller"]
    assert p.check([]) == "" and p.admits()  # silence is the watchdog's business


def test_a_second_publisher_is_a_fault_until_the_graph_is_right_long_enough():
    p = CommanderPolicy("bam_controller")
    p.check([CTRL])
    assert p.check([CTRL, ROGUE]) == "fault"
    assert p.fault == "2 publishers on /bam/command: /bam_controller, /rogue"
    assert p.check([CTRL, ROGUE]) == ""  # still the same fault: one event
    assert not p.admits() and p.counts["commands_refused"] == 1
    events = [p.check([CTRL]) for _ in range(RECOVER_CHECKS)]
    assert events == [""] * (RECOVER_CHECKS - 1) + ["recovered"]
    assert p.admits() and p.counts == {
        "commands_refused": 1,
        "commander_faults": 1,
        "commander_recoveries": 1,
    }


def test_a_glitch_restarts_the_recovery_count():
    p = CommanderPolicy("bam_controller", recover_checks=3)
    p.check([ROGUE])
    assert p.fault == "command publisher /rogue is not the expected commander /bam_controller"
    p.check([CTRL])
    p.check([CTRL])
    p.check([CTRL, ROGUE])  # the rogue is back for one check
    assert [p.check([CTRL]) for _ in range(3)] == ["", "", "recovered"]
    assert p.counts["commander_faults"] == 1


def test_a_lone_unknown_name_is_refused_without_a_fault():
    p = CommanderPolicy("bam_controller")
    assert p.check([("/", UNKNOWN_NODE_NAME)]) == ""
    assert p.refusing and not p.fault and not p.admits()
    assert p.check([CTRL]) == "" and p.admits()  # identified: accepted at once
    assert p.counts["commander_faults"] == 0


def test_an_unknown_name_does_not_count_towards_recovery():
    p = CommanderPolicy("bam_controller", recover_checks=2)
    p.check([ROGUE])
    for _ in range(5):
        assert p.check([("/", UNKNOWN_NODE_NAME)]) == ""
    assert p.fault and [p.check([CTRL]) for _ in range(2)] == ["", "recovered"]


def test_namespaces_are_part_of_the_names():
    p = CommanderPolicy("bam_controller", namespace="lab")
    assert p.check([("/lab/", "bam_controller")]) == ""
    assert p.publishers == ["/lab/bam_controller"]


def test_the_expected_commander_of_another_namespace_is_a_rogue():
    """Two graphs in one domain (namespaces left and right): the right controller publishing on
    the left's command topic is refused by the left driver."""
    p = CommanderPolicy("bam_controller", namespace="/left")
    assert p.check([("/right", "bam_controller")]) == "fault"
    assert p.fault == (
        "command publisher /right/bam_controller is not the expected commander /left/bam_controller"
    )
    q = CommanderPolicy("bam_controller", namespace="/left")
    assert q.check([("/left", "bam_controller")]) == ""
    r = CommanderPolicy("bam_controller", namespace="/left", recover_checks=1)
    r.check([("/left", "bam_controller"), ("/", "rogue")])
    assert r.fault.startswith("2 publishers on /left/bam/command:")


def test_health():
    p = CommanderPolicy("bam_controller")
    gate = {"commands_future": 2, "commands_past": 3}
    h = p.health(gate, 4)
    assert h.level == OK and h.values["commands_future"] == 2 and h.values["commands_rejected"] == 4
    p.check([CTRL, ROGUE])
    h = p.health(gate, 4)
    assert h.level == ERROR and h.values["refusing"] is True
    assert h.message.startswith("refusing commands (safe state): 2 publishers")
