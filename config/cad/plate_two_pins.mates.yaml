# A plate onto two pins (over-constrained: the second pin repeats what the first pin and the
# face already fix), neutral format (docs/cad_import.md). Assembly frame = base frame: top face
# of the base, x through both pins (100 mm apart), z up. Plate frame: centre of its bottom face.
format: etasl_ros_control/cad_mates
version: 1
assembly: plate_two_pins
units: {length: m, angle: rad}
components:
  - name: base
    fixed: true
    pose: {position: [0.0, 0.0, 0.0], quaternion: [0, 0, 0, 1]}
    geometry:
      - {shape: box, size: [0.2, 0.1, 0.02], position: [0.08, 0.0, -0.01]}
      - {shape: cylinder, radius: 0.005, length: 0.02, position: [0.03, 0.0, 0.01]}
      - {shape: cylinder, radius: 0.005, length: 0.02, position: [0.13, 0.0, 0.01]}
  - name: plate
    pose: {position: [0.08, 0.0, 0.0], quaternion: [0, 0, 0, 1]}
    grasp: {position: [0.0, 0.0, 0.01], rpy: [3.141592653589793, 0.0, 0.0]}   # top face centre, tool z down
    geometry:
      - {shape: box, size: [0.16, 0.06, 0.01], position: [0.0, 0.0, 0.005]}
mates:
  - name: Coincident1        # plate on the base's top face
    type: coincident
    alignment: anti_aligned
    entities:
      - {component: base, type: plane, point: [0.08, 0.04, 0.0], direction: [0, 0, 1]}
      - {component: plate, type: plane, point: [0.08, 0.02, 0.0], direction: [0, 0, -1]}
  - name: Concentric1        # hole 1 on pin 1
    type: concentric
    alignment: aligned
    entities:
      - {component: base, type: cylinder, point: [0.03, 0.0, 0.01], direction: [0, 0, 1], radius1: 0.005}
      - {component: plate, type: cylinder, point: [0.03, 0.0, 0.005], direction: [0, 0, 1], radius1: 0.005}
  - name: Concentric2        # hole 2 on pin 2
    type: concentric
    alignment: aligned
    entities:
      - {component: base, type: cylinder, point: [0.13, 0.0, 0.01], direction: [0, 0, 1], radius1: 0.005}
      - {component: plate, type: cylinder, point: [0.13, 0.0, 0.005], direction: [0, 0, 1], radius1: 0.005}
