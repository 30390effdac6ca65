#!/usr/bin/env python3
"""rostest node for test/cad_assembly.test: the generated sequence succeeds and the scene has 5 pegs inserted."""
import json
import sys
import unittest

import rospy
import rostest
from std_msgs.msg import String


class CadAssemblyTest(unittest.TestCase):
    def test_peg_bar_inserted(self):
        rospy.init_node("cad_assembly_check")
        msg = rospy.wait_for_message("/cad_sequence/result", String, timeout=rospy.get_param("~timeout", 200.0))
        res = json.loads(msg.data)
        self.assertEqual(res["outcome"], "succeeded", res.get("reason"))
        pegs = res["scene"]["pegs"]
        self.assertEqual([pegs[f"peg_{i}"]["passed"] for i in range(1, 6)], [True] * 5)
        self.assertIn("DOF removed 5, DOF left 1", rospy.get_param("/cad_assembly/report"))


if __name__ == "__main__":
    rostest.rosrun("etasl_ros_control", "cad_assembly", CadAssemblyTest, sys.argv)
