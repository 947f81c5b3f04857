# Two-target watcher (attn_cli/policies/search.py, WatchPolicy): stands where every belief is in
# view at once, else where it can turn between them; otherwise (and with one target) it is
# the searcher (agent=search), whose settings come first.
name: watch
standoff: 2.0          # preferred distance to the belief while tracking [m]
heading_weight: 0.5    # metres of cost-to-go one radian of heading off the path is worth
clearance_cost: 2.0    # extra cost per cell within 0.8 m of the collision margin
replan_dist: 2.0       # recompute the cost-to-go field when its goal moved this far [m]
edge_cost: 0.0         # extra cost [m] of a next pose next to the collision margin
lost_sd: 4.0           # belief position SD [m] above which an unseen target counts as lost
                       # (search's is 1.5; watching from afar, 4 tracked better)
discount_dist: 10.0    # search goals: belief mass discounted by exp(-distance / this) [m]
view_cells: 13         # goals scored by the unscanned mass in a square this many cells wide
search_sd: 10.0        # cap on the belief SD [m] the search mass uses (it grows unbounded)
view_range: 8.0        # several targets: stand where every belief is at most this far [m]
view_fov_deg: 90.0     # ... and inside a cone this wide (the sensor's is 120 degrees)
min_range: 1.5         # ... and at least this far [m]
face_weight: 2.0       # metres of cost-to-go one radian off the beliefs' mean direction is worth
pair_range: 9.0        # ... else where every belief is at most this far, turning between them [m]
