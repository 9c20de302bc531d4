"""Run inside the rehearsal's shell (test_rehearsal.py): wait until the driver commands the
simulated device over CAN without a fault, print one line ``rehearsal probe: OK ...`` and exit 0;
exit 1 with the latest statuses if that does not happen within the timeout."""

from __future__ import annotations

import os
import sys

from node_helpers import Diagnostics
from ros_helpers import DEFAULT_TIMEOUT, RosTestContext

CAN, STATE = "bam_driver: can", "bam_driver: state"


def main() -> int:
    domain = int(os.environ.get("ROS_DOMAIN_ID", "0"))  # the graph's, not a test session's
    ctx = RosTestContext(domain_id=domain, node_name="bam_rehearsal_probe")
    try:
        diag = Diagnostics(ctx)
        state = diag.wait(
            STATE,
            lambda v: v["watchdog"] == "commanding" and int(v["commands"]) > 1000,
            timeout=2 * DEFAULT_TIMEOUT,
            also=(CAN,),
        )
        can = diag.wait(CAN, lambda v: int(v["cycle"]) > 2000, also=(STATE,))
        if can["faults"] != "0" or state["fault"] != "":
            print(f"rehearsal probe: FAULT can={can} state={state}", flush=True)
            return 1
        print(
            f"rehearsal probe: OK cycle={can['cycle']} faults={can['faults']} "
            f"drive={can['drive_state']} commands={state['commands']}",
            flush=True,
        )
        return 0
    except AssertionError as exc:
        print(f"rehearsal probe: TIMEOUT {exc}", flush=True)
        return 1
    finally:
        ctx.close()


if __name__ == "__main__":
    sys.exit(main())
