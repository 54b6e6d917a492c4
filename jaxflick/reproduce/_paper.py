"""The paper's stated numbers that the stages compare with (targets, never outputs)."""

KH_STAR = 0.552  # critical k_H of the Table I mean geometry (§III.A, Fig 3d)
