# Shaft with a key into a hub (concentric + coincident + parallel), neutral format
# (docs/cad_import.md). Assembly frame = hub frame: centre of the hub's bottom face, z along the
# bore axis (up). The hub is 20 mm thick; the shaft's collar seats on the hub's top face and its
# key (4 mm wide, on the +x side) slides in the keyway. Shaft frame: centre of the collar's
# bottom face, z up the shaft. Plane normals point out of the part's material.
format: etasl_ros_control/cad_mates
version: 1
assembly: shaft_key_hub
units: {length: m, angle: rad}
components:
  - name: hub
    fixed: true
    pose: {position: [0.0, 0.0, 0.0], quaternion: [0, 0, 0, 1]}
    geometry:   # a ring around the bore, drawn and path-checked as four blocks
      - {shape: box, size: [0.02, 0.06, 0.02], position: [0.02, 0.0, 0.01]}
      - {shape: box, size: [0.02, 0.06, 0.02], position: [-0.02, 0.0, 0.01]}
      - {shape: box, size: [0.02, 0.02, 0.02], position: [0.0, 0.02, 0.01]}
      - {shape: box, size: [0.02, 0.02, 0.02], position: [0.0, -0.02, 0.01]}
  - name: shaft
    pose: {position: [0.0, 0.0, 0.02], quaternion: [0, 0, 0, 1]}
    grasp: {position: [0.0, 0.0, 0.01], rpy: [3.141592653589793, 0.0, 0.0]}   # on top of the collar, tool z down
    geometry:
      - {shape: cylinder, radius: 0.01, length: 0.06, position: [0.0, 0.0, -0.03]}
      - {shape: cylinder, radius: 0.015, length: 0.01, position: [0.0, 0.0, 0.005]}
      - {shape: box, size: [0.003, 0.004, 0.02], position: [0.0115, 0.0, -0.01]}
mates:
  - name: Concentric1        # shaft in the bore
    type: concentric
    alignment: aligned
    flipped: false
    entities:
      - {component: hub, type: cylinder, point: [0.0, 0.0, 0.01], direction: [0, 0, 1], radius1: 0.01}
      - {component: shaft, type: cylinder, point: [0.0, 0.0, -0.01], direction: [0, 0, 1], radius1: 0.01}
  - name: Coincident1        # collar face on the hub's top face
    type: coincident
    alignment: anti_aligned
    flipped: false
    entities:
      - {component: hub, type: plane, point: [0.02, 0.0, 0.02], direction: [0, 0, 1]}
      - {component: shaft, type: plane, point: [0.012, 0.0, 0.02], direction: [0, 0, -1]}
  - name: Parallel1          # key side face parallel to the keyway's side face
    type: parallel
    alignment: anti_aligned
    flipped: false
    entities:
      - {component: hub, type: plane, point: [0.0115, 0.002, 0.01], direction: [0, -1, 0]}
      - {component: shaft, type: plane, point: [0.0115, 0.002, 0.01], direction: [0, 1, 0]}
