"""Drafts: model folders written from CAD files for a person to complete (``import-freecad``)."""
