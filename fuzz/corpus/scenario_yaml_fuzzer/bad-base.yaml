base: nothing
num_views: -1
