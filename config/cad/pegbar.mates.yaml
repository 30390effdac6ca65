# Neutral mate file of the peg bar (5 h6 pegs in the block), converted from pegbar_calc.txt +
# pegbar_side.yaml by `cad_to_task config/cad/pegbar_calc.txt --neutral <file>`. Assembly frame = block frame.
format: etasl_ros_control/cad_mates
version: 1
assembly: pegbar
units:
  length: m
  angle: rad
dims: [0.145, 0.04, 0.25]
removal_flags:
  component: peg5
  flags: [0, 0, 0, 0, 1, 0]
components:
- name: block
  fixed: true
  pose:
    position: [0.0, 0.0, 0.0]
    quaternion: [0.0, 0.0, 0.0, 1.0]
  geometry:
  - shape: box
    size: [0.25, 0.04, 0.04]
    position: [0.125, 0.0, -0.02]
    quaternion: [0.0, 0.0, 0.0, 1.0]
- name: peg1
  pose:
    position: [0.025, 0.0, -0.015]
    quaternion: [1.0, 0.0, 0.0, 0.0]
  grasp:
    position: [0.0, 0.0, -0.105]
    quaternion: [0.0, 0.0, 0.0, 1.0]
  geometry:
  - shape: cylinder
    radius: 0.009995
    length: 0.12
    position: [0.0, 0.0, -0.06]
    quaternion: [0.0, 0.0, 0.0, 1.0]
- name: peg2
  pose:
    position: [0.075, 0.0, -0.015]
    quaternion: [1.0, 0.0, 0.0, 0.0]
  grasp:
    position: [0.0, 0.0, -0.105]
    quaternion: [0.0, 0.0, 0.0, 1.0]
  geometry:
  - shape: cylinder
    radius: 0.009995
    length: 0.12
    position: [0.0, 0.0, -0.06]
    quaternion: [0.0, 0.0, 0.0, 1.0]
- name: peg3
  pose:
    position: [0.125, 0.0, -0.015]
    quaternion: [1.0, 0.0, 0.0, 0.0]
  grasp:
    position: [0.0, 0.0, -0.105]
    quaternion: [0.0, 0.0, 0.0, 1.0]
  geometry:
  - shape: cylinder
    radius: 0.009995
    length: 0.12
    position: [0.0, 0.0, -0.06]
    quaternion: [0.0, 0.0, 0.0, 1.0]
- name: peg4
  pose:
    position: [0.175, 0.0, -0.015]
    quaternion: [1.0, 0.0, 0.0, 0.0]
  grasp:
    position: [0.0, 0.0, -0.105]
    quaternion: [0.0, 0.0, 0.0, 1.0]
  geometry:
  - shape: cylinder
    radius: 0.009995
    length: 0.12
    position: [0.0, 0.0, -0.06]
    quaternion: [0.0, 0.0, 0.0, 1.0]
- name: peg5
  pose:
    position: [0.225, 0.0, -0.015]
    quaternion: [1.0, 0.0, 0.0, 0.0]
  grasp:
    position: [0.0, 0.0, -0.105]
    quaternion: [0.0, 0.0, 0.0, 1.0]
  insertion_direction: [0.0, 0.0, -1.0]
  geometry:
  - shape: cylinder
    radius: 0.009995
    length: 0.12
    position: [0.0, 0.0, -0.06]
    quaternion: [0.0, 0.0, 0.0, 1.0]
mates:
- name: Concentric1
  type: concentric
  alignment: anti_aligned
  flipped: false
  can_be_flipped: false
  entities:
  - component: block
    type: cylinder
    point: [0.025, 0.0, -0.01]
    direction: [0.0, 0.0, 1.0]
    radius1: 0.01
    radius2: 0.0
  - component: peg1
    type: cylinder
    point: [0.025, 0.0, 0.045]
    direction: [0.0, 0.0, -1.0]
    radius1: 0.009995
    radius2: 0.0
- name: Distance1
  type: distance
  alignment: closest
  flipped: false
  value: 0.005
  can_be_flipped: true
  entities:
  - component: block
    type: plane
    point: [0.025, 0.0, -0.02]
    direction: [0.0, 0.0, 1.0]
    radius1: 0.0
    radius2: 0.0
  - component: peg1
    type: circle
    point: [0.025, 0.0, -0.015]
    direction: [0.0, 0.0, -1.0]
    radius1: 0.01
    radius2: 0.0
- name: Concentric2
  type: concentric
  alignment: anti_aligned
  flipped: false
  can_be_flipped: false
  entities:
  - component: block
    type: cylinder
    point: [0.075, 0.0, -0.01]
    direction: [0.0, 0.0, 1.0]
    radius1: 0.01
    radius2: 0.0
  - component: peg2
    type: cylinder
    point: [0.075, 0.0, 0.045]
    direction: [0.0, 0.0, -1.0]
    radius1: 0.009995
    radius2: 0.0
- name: Distance2
  type: distance
  alignment: closest
  flipped: false
  value: 0.005
  can_be_flipped: true
  entities:
  - component: block
    type: plane
    point: [0.075, 0.0, -0.02]
    direction: [0.0, 0.0, 1.0]
    radius1: 0.0
    radius2: 0.0
  - component: peg2
    type: circle
    point: [0.075, 0.0, -0.015]
    direction: [0.0, 0.0, -1.0]
    radius1: 0.01
    radius2: 0.0
- name: Concentric3
  type: concentric
  alignment: anti_aligned
  flipped: false
  can_be_flipped: false
  entities:
  - component: block
    type: cylinder
    point: [0.125, 0.0, -0.01]
    direction: [0.0, 0.0, 1.0]
    radius1: 0.01
    radius2: 0.0
  - component: peg3
    type: cylinder
    point: [0.125, 0.0, 0.045]
    direction: [0.0, 0.0, -1.0]
    radius1: 0.009995
    radius2: 0.0
- name: Distance3
  type: distance
  alignment: closest
  flipped: false
  value: 0.005
  can_be_flipped: true
  entities:
  - component: block
    type: plane
    point: [0.125, 0.0, -0.02]
    direction: [0.0, 0.0, 1.0]
    radius1: 0.0
    radius2: 0.0
  - component: peg3
    type: circle
    point: [0.125, 0.0, -0.015]
    direction: [0.0, 0.0, -1.0]
    radius1: 0.01
    radius2: 0.0
- name: Concentric4
  type: concentric
  alignment: anti_aligned
  flipped: false
  can_be_flipped: false
  entities:
  - component: block
    type: cylinder
    point: [0.175, 0.0, -0.01]
    direction: [0.0, 0.0, 1.0]
    radius1: 0.01
    radius2: 0.0
  - component: peg4
    type: cylinder
    point: [0.175, 0.0, 0.045]
    direction: [0.0, 0.0, -1.0]
    radius1: 0.009995
    radius2: 0.0
- name: Distance4
  type: distance
  alignment: closest
  flipped: false
  value: 0.005
  can_be_flipped: true
  entities:
  - component: block
    type: plane
    point: [0.175, 0.0, -0.02]
    direction: [0.0, 0.0, 1.0]
    radius1: 0.0
    radius2: 0.0
  - component: peg4
    type: circle
    point: [0.175, 0.0, -0.015]
    direction: [0.0, 0.0, -1.0]
    radius1: 0.01
    radius2: 0.0
- name: Concentric5
  type: concentric
  alignment: anti_aligned
  flipped: false
  can_be_flipped: false
  entities:
  - component: block
    type: cylinder
    point: [0.225, 0.0, -0.01]
    direction: [0.0, 0.0, 1.0]
    radius1: 0.01
    radius2: 0.0
  - component: peg5
    type: cylinder
    point: [0.225, 0.0, 0.045]
    direction: [0.0, 0.0, -1.0]
    radius1: 0.009995
    radius2: 0.0
- name: Distance5
  type: distance
  alignment: closest
  flipped: false
  value: 0.005
  can_be_flipped: true
  entities:
  - component: block
    type: plane
    point: [0.225, 0.0, -0.02]
    direction: [0.0, 0.0, 1.0]
    radius1: 0.0
    radius2: 0.0
  - component: peg5
    type: circle
    point: [0.225, 0.0, -0.015]
    direction: [0.0, 0.0, -1.0]
    radius1: 0.01
    radius2: 0.0
assumptions:
- 'component ''block'': rotation identity (the exporter writes only the origin translation [0.0, 0.0, 0.0] mm)'
- 'component ''peg5'': insertion direction [0.0, 0.0, -1.0] = minus the only removal direction z+ of the dir line
  (line 22)'
