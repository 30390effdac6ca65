# Side file of pegbar_calc.txt / pegbar_read.txt: what the thesis exporter does not write
# (docs/cad_import.md "Side file"). Units: metres and radians.
# Assembly frame = block (bar) frame of config/peg_layout.yaml: top face at one end of the
# centre line, x along the bar, z up. Peg frame: origin at the tip centre, z along the peg
# axis towards the tip (pointing down into the hole when inserted).
assembly: pegbar
units: {length: m, angle: rad}
base: block
components:
  block:
    geometry:
      - {shape: box, size: [0.25, 0.04, 0.04], position: [0.125, 0.0, -0.02]}
  peg1:
    rotation: {rpy: [3.141592653589793, 0.0, 0.0]}   # peg z down when inserted
    grasp: {position: [0.0, 0.0, -0.105]}            # tool frame 0.105 m behind the tip
    geometry:
      - {shape: cylinder, radius: 0.009995, length: 0.12, position: [0.0, 0.0, -0.06]}
  peg2:
    rotation: {rpy: [3.141592653589793, 0.0, 0.0]}   # peg z down when inserted
    grasp: {position: [0.0, 0.0, -0.105]}            # tool frame 0.105 m behind the tip
    geometry:
      - {shape: cylinder, radius: 0.009995, length: 0.12, position: [0.0, 0.0, -0.06]}
  peg3:
    rotation: {rpy: [3.141592653589793, 0.0, 0.0]}   # peg z down when inserted
    grasp: {position: [0.0, 0.0, -0.105]}            # tool frame 0.105 m behind the tip
    geometry:
      - {shape: cylinder, radius: 0.009995, length: 0.12, position: [0.0, 0.0, -0.06]}
  peg4:
    rotation: {rpy: [3.141592653589793, 0.0, 0.0]}   # peg z down when inserted
    grasp: {position: [0.0, 0.0, -0.105]}            # tool frame 0.105 m behind the tip
    geometry:
      - {shape: cylinder, radius: 0.009995, length: 0.12, position: [0.0, 0.0, -0.06]}
  peg5:
    rotation: {rpy: [3.141592653589793, 0.0, 0.0]}   # peg z down when inserted
    grasp: {position: [0.0, 0.0, -0.105]}            # tool frame 0.105 m behind the tip
    geometry:
      - {shape: cylinder, radius: 0.009995, length: 0.12, position: [0.0, 0.0, -0.06]}
mates:
  Distance1: {value: 0.005, flipped: false}   # tip 5 mm above the hole bottom (15 mm deep)
  Distance2: {value: 0.005, flipped: false}   # tip 5 mm above the hole bottom (15 mm deep)
  Distance3: {value: 0.005, flipped: false}   # tip 5 mm above the hole bottom (15 mm deep)
  Distance4: {value: 0.005, flipped: false}   # tip 5 mm above the hole bottom (15 mm deep)
  Distance5: {value: 0.005, flipped: false}   # tip 5 mm above the hole bottom (15 mm deep)
