induction:
  lanes: 0
