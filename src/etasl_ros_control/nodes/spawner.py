"""spawner: load and start controllers, stop and unload them on shutdown (as ros_control's).

Usage: ``spawner [--stopped] [--namespace NS] [--timeout S] [--shutdown-timeout S] name [name ...]``

Waits up to ``--timeout`` [s] (default 30) for ``NS/controller_manager`` services,
loads every controller, starts them all in one STRICT switch (unless
``--stopped``), then stays alive; on SIGINT/shutdown it stops and unloads them.
Exit code 1 when loading or starting fails.
"""
from __future__ import annotations

import argparse
import sys

import rospy


def main(argv: list[str] | None = None) -> None:
    from etasl_ros_control.srv import LoadController, SwitchController, UnloadController

    argv = rospy.myargv(sys.argv if argv is None else argv)[1:]
    ap = argparse.ArgumentParser(prog="spawner", description=__doc__.splitlines()[0])
    ap.add_argument("controllers", nargs="+")
    ap.add_argument("--stopped", action="store_true", help="load but do not start")
    ap.add_argument("--namespace", default="", help="namespace of the controller_manager")
    ap.add_argument("--timeout", type=float, default=30.0, help="wait for the services [s]")
    ap.add_argument("--shutdown-timeout", type=float, default=10.0, help="wait on shutdown [s]")
    args = ap.parse_args(argv)
    rospy.init_node("spawner", anonymous=True)
    ns = (args.namespace.rstrip("/") + "/controller_manager") if args.namespace else "controller_manager"
    try:
        for s in ("load_controller", "switch_controller", "unload_controller"):
            rospy.wait_for_service(f"{ns}/{s}", timeout=args.timeout)
    except rospy.ROSException:
        rospy.logerr(f"spawner: controller manager services not available at {ns} within {args.timeout} s")
        sys.exit(1)
    load = rospy.ServiceProxy(f"{ns}/load_controller", LoadController)
    switch = rospy.ServiceProxy(f"{ns}/switch_controller", SwitchController)
    unload = rospy.ServiceProxy(f"{ns}/unload_controller", UnloadController)
    loaded: list[str] = []

    def cleanup() -> None:
        try:
            if not args.stopped and loaded:
                switch(start_controllers=[], stop_controllers=loaded, strictness=1,
                       start_asap=False, timeout=args.shutdown_timeout)
            for n in loaded:
                unload(n)
        except (rospy.ServiceException, rospy.ROSException) as e:
            rospy.logwarn(f"spawner: shutdown cleanup failed: {e}")

    for n in args.controllers:
        if not load(n).ok:
            rospy.logerr(f"spawner: failed to load controller '{n}'")
            cleanup()
            sys.exit(1)
        loaded.append(n)
        rospy.loginfo(f"spawner: loaded {n}")
    if not args.stopped:
        if not switch(start_controllers=loaded, stop_controllers=[], strictness=2, start_asap=False,
                      timeout=0.0).ok:
            rospy.logerr(f"spawner: failed to start controllers {loaded}")
            cleanup()
            sys.exit(1)
        rospy.loginfo(f"spawner: started {loaded}")
    rospy.on_shutdown(cleanup)
    rospy.spin()


if __name__ == "__main__":
    main()
