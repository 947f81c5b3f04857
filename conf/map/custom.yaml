# Your own obstacle library: a folder of JSON files, each with a `grid` of 0/1 rows (at most
# 50x50). Use: attn simulate map=custom map.name=/path/to/folder
name: ???
