# No obstacles; border walls only.
name: empty
