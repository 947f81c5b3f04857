# Map-aware searcher (attn_cli/policies/search.py): tracks the belief in sight, walks the
# shortest path to it out of sight, and once the target is not there, goes to the unscanned
# free cell with the most belief mass. A hand-written "navigate, then explore" baseline.
name: search
standoff: 2.0          # preferred distance to the belief while tracking [m]
heading_weight: 0.5    # metres of cost-to-go one radian of heading off the path is worth
clearance_cost: 2.0    # extra cost per cell within 0.8 m of the collision margin
replan_dist: 2.0       # recompute the cost-to-go field when its goal moved this far [m]
edge_cost: 0.0         # extra cost [m] of a next pose next to the collision margin
lost_sd: 1.5           # belief position SD [m] above which an unseen target counts as lost
discount_dist: 10.0    # search goals: belief mass discounted by exp(-distance / this) [m]
view_cells: 13         # goals scored by the unscanned mass in a square this many cells wide
search_sd: 10.0        # cap on the belief SD [m] the search mass uses (it grows unbounded)
