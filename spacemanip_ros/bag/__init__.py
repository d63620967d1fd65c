"""MCAP recording, reading and replay in the rosbag2 layout."""
