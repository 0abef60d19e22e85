# V4 engine read straight from its FreeCAD Assembly4 assembly (cad/asm_V4.FCStd): four
# slider-cranks on one crankshaft, one closed-loop substructure driven by the crank angle.
name: v4_engine
units: {length: mm, angle: deg, mass: kg}
links:
  1: block
  2: crankshaft
  3: rod1
  4: rod2
  5: rod3
  6: rod4
  7: piston1
  8: piston2
  9: piston3
  10: piston4
joints:
  1-2: {type: revolute, velocity: 36000}   # main bearings
  2-3: {type: revolute}                    # big ends
  2-4: {type: revolute}
  2-5: {type: revolute}
  2-6: {type: revolute}
  3-7: {type: revolute}                    # wrist pins (the cut joints)
  4-8: {type: revolute}
  5-9: {type: revolute}
  6-10: {type: revolute}
  1-7: {type: prismatic}                   # pistons in their bores
  1-8: {type: prismatic}
  1-9: {type: prismatic}
  1-10: {type: prismatic}
tree: [1-2, 2-3, 2-4, 2-5, 2-6, 1-7, 1-8, 1-9, 1-10]
substructures:
  - name: engine
    joints: [1-2, 2-3, 2-4, 2-5, 2-6, 3-7, 4-8, 5-9, 6-10, 1-7, 1-8, 1-9, 1-10]
    inputs: [q_1_2]
    solver: auto
cad:
  file: cad/asm_V4.FCStd
  parts:        # link -> the Assembly4 parts (App::Link objects) it is made of
    block: [Cylindre_1, Cylindre_2, Cylindre_3, Cylindre_4]
    crankshaft: [Crankshaft]
    rod1: [Bielle_1]
    rod2: [Bielle_2]
    rod3: [Bielle_3]
    rod4: [Bielle_4]
    piston1: [Piston_1]
    piston2: [Piston_2]
    piston3: [Piston_3]
    piston4: [Piston_4]
frames:         # two-frame name -> the CAD's coordinate system ("<part>#<LCS>")
  # big ends: the rod's crank-pin LCS, on both the crankshaft and the rod
  F_2_3_2: "Bielle_1#LCS_CrankShaft"
  F_2_3_3: "Bielle_1#LCS_CrankShaft"
  F_2_4_2: "Bielle_2#LCS_CrankShaft"
  F_2_4_4: "Bielle_2#LCS_CrankShaft"
  F_2_5_2: "Bielle_3#LCS_CrankShaft"
  F_2_5_5: "Bielle_3#LCS_CrankShaft"
  F_2_6_2: "Bielle_4#LCS_CrankShaft"
  F_2_6_6: "Bielle_4#LCS_CrankShaft"
  # wrist pins: the rod's small-end LCS
  F_3_7_3: "Bielle_1#LCS_0"
  F_3_7_7: "Bielle_1#LCS_0"
  F_4_8_4: "Bielle_2#LCS_0"
  F_4_8_8: "Bielle_2#LCS_0"
  F_5_9_5: "Bielle_3#LCS_0"
  F_5_9_9: "Bielle_3#LCS_0"
  F_6_10_6: "Bielle_4#LCS_0"
  F_6_10_10: "Bielle_4#LCS_0"
  # bores: the piston's LCS_0 has its z along the bore
  F_1_7_1: "Piston_1#LCS_0"
  F_1_7_7: "Piston_1#LCS_0"
  F_1_8_1: "Piston_2#LCS_0"
  F_1_8_8: "Piston_2#LCS_0"
  F_1_9_1: "Piston_3#LCS_0"
  F_1_9_9: "Piston_3#LCS_0"
  F_1_10_1: "Piston_4#LCS_0"
  F_1_10_10: "Piston_4#LCS_0"
  # frames of interest
  F_7_pin: "Piston_1#LCS_axis"
