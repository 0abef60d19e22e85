"""The mechanism spec: ``mechanism.yaml`` (yaml_file.py) or a ``mechanism.py`` class
(python.py), parsed into one Spec record (parse.py) section by section (sections.py)."""
