"""rclpy nodes: thin wrappers over spacemanip_ros.core (plumbing only)."""
