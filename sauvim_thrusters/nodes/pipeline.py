"""sauvim_pipeline: allocator, driver and estimator composed in one process and one executor.

Same nodes, names, topics and parameters as the three separate executables; intra-process
hops skip a process boundary (see the speed benchmark in the README).
"""

import sys

from .allocator_node import AllocatorNode
from .estimator_node import EstimatorNode
from ..ros.node_runtime import run_nodes
from .thruster_driver_node import ThrusterDriverNode


def main(args=None):
    sys.exit(run_nodes([AllocatorNode, ThrusterDriverNode, EstimatorNode], args,
                       'sauvim_pipeline'))


if __name__ == '__main__':
    main()
