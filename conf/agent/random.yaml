# Uniformly random motion primitives: the floor every agent must beat.
name: random
