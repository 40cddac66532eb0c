"""Planning: footstep plans, gaits, ZMP and CoM references, swing feet."""
