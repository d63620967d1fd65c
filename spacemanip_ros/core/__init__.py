"""Pure numpy/scipy core of spacemanip_ros: no rclpy import anywhere below this package."""
