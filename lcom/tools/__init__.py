"""The commands around a search: detector training and statistics, reports, pictures, replay of logged
looks (MCAP, ROS bags) and the robot-side server. Each is ``python -m lcom.<tool>``."""
