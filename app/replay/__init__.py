"""``fi-demo replay FILE``: play a recorded demonstration back, offline."""
