#!/usr/bin/env bash
# Ros.NodePlansFromAPointCloudMap: a real roscore on 127.0.0.1 (a free port, its own ROS_HOME
# and logs under the build tree), trg_planner_node and trg_publish_cloud (data/olinda_50m.tif at
# 0.1 m as a latched PointCloud2) started by roslaunch with ros/launch/trg_planner.launch and a
# zones YAML (a keep-out and an avoid GeoJSON file written here), and tests/ros/plan_client.py
# publishing the pose, goals and zone polygons and checking the paths, metrics, markers and the
# traversability grid. Then the node's log: one line per graph build and per plan, and the
# warning for the polygon in a frame without a transform. Every process started here runs in
# its own process group and is stopped on exit, whatever happens.
#   usage: node_test.sh SOURCE_DIR ROS_PACKAGE_DIR WORK_DIR
set -u
src=$1 pkgs=$2 work=$3
limit=${TRG_ROS_TEST_TIMEOUT:-120}
py=/usr/bin/python3

rm -rf "$work"
mkdir -p "$work"
export ROS_HOME=$work/ros_home ROS_LOG_DIR=$work/log
export ROS_IP=127.0.0.1 ROS_HOSTNAME=127.0.0.1
export ROS_PACKAGE_PATH=$pkgs
export PYTHONUNBUFFERED=1
port=$($py -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
export ROS_MASTER_URI=http://127.0.0.1:$port

groups=()
stop_all() {
  local g
  for g in "${groups[@]}"; do kill -TERM -- "-$g" 2>/dev/null; done
  for _ in $(seq 50); do
    local alive=0
    for g in "${groups[@]}"; do kill -0 -- "-$g" 2>/dev/null && alive=1; done
    [ $alive = 0 ] && break
    sleep 0.1
  done
  for g in "${groups[@]}"; do kill -KILL -- "-$g" 2>/dev/null; done
  groups=()
}
trap stop_all EXIT
trap 'exit 2' INT TERM

# start a command in a new session (its own process group, id = its pid)
start() {
  local log=$1
  shift
  setsid "$@" >"$log" 2>&1 </dev/null &
  groups+=($!)
}

show_logs() {
  echo "--- roscore.log"; tail -n 20 "$work/roscore.log"
  echo "--- node.log"; tail -n 40 "$work/node.log"
}

t0=$(date +%s.%N)
elapsed() { $py -c "import sys; print('%.1f' % (float(sys.argv[2]) - float(sys.argv[1])))" "$t0" "$(date +%s.%N)"; }

start "$work/roscore.log" roscore -p "$port"
ok=0
for _ in $(seq 200); do
  if $py -c "import sys, xmlrpc.client as x; x.ServerProxy(sys.argv[1]).getSystemState('/probe')" "$ROS_MASTER_URI" 2>/dev/null; then
    ok=1
    break
  fi
  sleep 0.1
done
if [ $ok = 0 ]; then
  echo "FAIL: roscore did not come up on $ROS_MASTER_URI"
  show_logs
  exit 1
fi
echo "roscore up on $ROS_MASTER_URI after $(elapsed) s"

# zone files in map metres (the map from a cloud has no CRS): 2 m squares off both routes
square() { echo "{\"type\": \"Polygon\", \"coordinates\": [[[$1, $2], [$3, $2], [$3, $4], [$1, $4], [$1, $2]]]}"; }
square 10 40 12 42 >"$work/keep_out.geojson"
square 40 20 42 22 >"$work/avoid.geojson"
printf 'keep_out: ["%s"]\navoid: ["%s:3"]\navoid_factor: 2.0\n' "$work/keep_out.geojson" "$work/avoid.geojson" \
  >"$work/zones.yaml"

# stdbuf: the nodes' stdout (ROS_INFO) line-buffered into the log, read below while they run
start "$work/node.log" stdbuf -oL -eL roslaunch --wait "$src/ros/launch/trg_planner.launch" map_resolution:=0.1 \
  cloud_file:="$src/data/olinda_50m.tif" cloud_resolution:=0.1 zones:="$work/zones.yaml"

# a 2 m square at 0.1 m with all touched cells: 20 x 20 to 22 x 22 cells
timeout --kill-after=5 "$limit" $py "$src/tests/ros/plan_client.py" --map "$src/data/olinda_50m.tif" \
  --resolution 0.1 --start 5,25 --goal 45,5 --goal2 40,45 --timeout 60 \
  --file-keep-out-cells 400,484 --file-avoid-cells 400,484
rc=$?
if [ $rc != 0 ]; then
  [ $rc = 124 ] && echo "FAIL: timed out after $limit s"
  show_logs
  exit 1
fi
log=$(sed -e "s/\x1b\[[0-9;]*m//g" "$work/node.log")
echo "$log" | grep -a -E "trg_planner_node:|trg_publish_cloud:" | sed -e "s/^/node: /"
need() {
  if ! echo "$log" | grep -a -q -E "$1"; then
    echo "FAIL: the node's log has no line matching '$1'"
    exit 1
  fi
}
need "trg_publish_cloud: .*: 250000 points \\(500 x 500 cells at 0.100 m"
need "trg_planner_node: zone file keep_out '$work/keep_out.geojson'"
need "trg_planner_node: graph built from \\(5, 25\\): [0-9]+ nodes, [0-9]+ edges in [0-9.e-]+ s$"
need "trg_planner_node: planned \\(new goal\\): found, [0-9.]+ m, W = [0-9.e-]+ in [0-9.e-]+ ms$"
need "trg_planner_node: planned \\(zones changed\\): found, [0-9.]+ m, W = [0-9.e-]+ in [0-9.e-]+ ms$"
need "avoid polygon refused: it is in frame 'nowhere', the map is in 'map'"
need "ERROR.*trg_planner_node: zone polygon: keep_out zone polygon 1 \\(4 vertices\\): .*not valid \\(self-intersecting"
need "trg_planner_node: keep_out polygon 1 \\(4 vertices\\) added"
# trg_publish_cloud refuses a file it cannot load with the loader's one line and exit 1
timeout 20 "$pkgs/trg_ros/trg_publish_cloud" __name:=bad_cloud _file:="$work/missing.tif" >"$work/bad_cloud.log" 2>&1
rc=$?
if [ $rc != 1 ] || ! grep -q "trg_publish_cloud: map '$work/missing.tif': no such file" "$work/bad_cloud.log"; then
  echo "FAIL: trg_publish_cloud on a missing file: exit $rc"
  cat "$work/bad_cloud.log"
  exit 1
fi
echo "integration test passed in $(elapsed) s"
