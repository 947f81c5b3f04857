# Random maps from the 8 training obstacles (reference: dynamic_map).
name: dynamic
