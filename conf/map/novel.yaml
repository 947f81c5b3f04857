# Random maps from the project's 6 novel obstacles (attn_cli/data/obstacles/novel), which no
# model trains on: a plus, a room with a doorway, four pillars, a diagonal bar, a comb, a disc.
name: novel
