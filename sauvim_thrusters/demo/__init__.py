"""``sauvim_demo``: the nodes started on a params file and commanded through a
scenario, its report, plot and bag, and the battery-sag scenario.
"""
