"""Files other tools open: a run written as a rosbag2 (MCAP) log (:mod:`dualmm.io.rosbag2`)."""
