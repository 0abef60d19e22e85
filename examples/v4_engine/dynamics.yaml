# Densities (kg/m^3): the exporters take exact mass properties from the CAD solids.
block: {density: 7200}       # cast iron
rod1: {density: 7850}        # steel
rod2: {density: 7850}
rod3: {density: 7850}
rod4: {density: 7850}
piston1: {density: 2700}     # aluminium
piston2: {density: 2700}
piston3: {density: 2700}
piston4: {density: 2700}
