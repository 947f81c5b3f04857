# Random maps from the 4 unseen obstacles (reference: dynamic_map_2).
name: unseen
