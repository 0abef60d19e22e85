"""FreeCAD documents read without FreeCAD: one .FCStd (document.py), the documents its links
bring in (links.py), Assembly4 attachment trees (attachments.py), FreeCAD 1.0 Assemblies and
their mechanism (assembly.py, kinematics.py, couplings.py, joint_intersection.py), frames named
by geometry (elements.py), shapes (shapes.py) and the live ``joints: from-cad`` merge (live.py)."""
