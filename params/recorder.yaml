# Recorder node (arena_sim/recorder_node.py): the contract's topics -> one rosbag2 (MCAP)
# directory. The launcher's --record sets bag to <out>/bags/<cell> and topics to
# --record-topics.
recorder:
  ros__parameters:
    bag: results/bags/run   # rosbag2 directory to create (must not exist)
    topics: [/clock, /map, /scan, /odom, /goal_pose, /plan, /subgoal, /local_plan, /cmd_vel, /obstacles, /arena/events]
