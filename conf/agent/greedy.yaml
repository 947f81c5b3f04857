# Greedy belief follower: each step, the collision-free motion primitive whose next pose is
# closest to `standoff` metres from the (most uncertain) predicted belief and faces it.
name: greedy
standoff: 2.0          # preferred distance to the belief [m]
heading_weight: 2.0    # metres of distance error one radian of bearing error is worth
