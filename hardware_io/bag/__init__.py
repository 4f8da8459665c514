"""A lab session as a ROS bag, written and read with ``rosbags`` (pure Python: no ROS install).

:mod:`.types` the message types and the topics (the conventions), :mod:`.write` the session recorder (a ROS 2
bag, MCAP storage), :mod:`.read` a recorded session's motion capture from a ROS 1 or ROS 2 bag.
"""
