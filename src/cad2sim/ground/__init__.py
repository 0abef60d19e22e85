"""The ground every layer stands on: errors, units, transforms, text made safe to show, the one
door for reading files, outputs installed whole (staging) and the user's private cache."""
