"""The ROS 2 layer: the two nodes, their shared node class and the message conversions.

``conversions`` imports no ROS module (the offline replay uses it too);
``node_common``, ``mass_node`` and ``cg_node`` import rclpy.
"""
