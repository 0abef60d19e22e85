"""The validated, immutable description of a mechanism: links, joints, frames, tree, dynamics."""
