# A box set into a corner (three coincident planes), neutral format in millimetres
# (docs/cad_import.md). Assembly frame = corner frame: the inner corner of floor and two walls,
# x and y along the walls, z up. The 100 x 80 x 60 mm box has its frame at its own corner.
format: etasl_ros_control/cad_mates
version: 1
assembly: box_corner
units: {length: mm, angle: deg}
components:
  - name: corner
    fixed: true
    pose: {position: [0, 0, 0], rpy: [0, 0, 0]}
    geometry:
      - {shape: box, size: [220, 220, 20], position: [90, 90, -10]}     # floor
      - {shape: box, size: [20, 220, 120], position: [-10, 90, 60]}     # wall at x = 0
      - {shape: box, size: [200, 20, 120], position: [100, -10, 60]}    # wall at y = 0
  - name: box
    pose: {position: [0, 0, 0], rpy: [0, 0, 0]}
    grasp: {position: [50, 40, 60], rpy: [180, 0, 0]}                   # top face centre, tool z down
    geometry:
      - {shape: box, size: [100, 80, 60], position: [50, 40, 30]}
mates:
  - name: Coincident1        # box bottom on the floor
    type: coincident
    alignment: anti_aligned
    entities:
      - {component: corner, type: plane, point: [150, 150, 0], direction: [0, 0, 1]}
      - {component: box, type: plane, point: [50, 40, 0], direction: [0, 0, -1]}
  - name: Coincident2        # box side against the wall at x = 0
    type: coincident
    alignment: anti_aligned
    entities:
      - {component: corner, type: plane, point: [0, 150, 50], direction: [1, 0, 0]}
      - {component: box, type: plane, point: [0, 40, 30], direction: [-1, 0, 0]}
  - name: Coincident3        # box side against the wall at y = 0
    type: coincident
    alignment: anti_aligned
    entities:
      - {component: corner, type: plane, point: [150, 0, 50], direction: [0, 1, 0]}
      - {component: box, type: plane, point: [50, 0, 30], direction: [0, -1, 0]}
