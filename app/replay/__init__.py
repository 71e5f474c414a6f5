"""``fi-demo replay FILE``: play a recorded demonstration back, offline (issue 24, part 3)."""
