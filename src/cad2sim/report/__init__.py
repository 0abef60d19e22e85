"""The mechanism documented for review: a LaTeX report with tables, FK equations and pictures."""
