"""The nodes, one module each (a Node class beside its pure logic), and the three
composed in one process (``pipeline``).
"""
