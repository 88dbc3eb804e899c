// trg_publish_cloud: publishes a map file (GeoTIFF or any raster trg reads, or a PCD/PLY point
// cloud) as sensor_msgs/PointCloud2, so that trg_planner_node can be tried without a robot
// (issue 15). The file is read through trg::io::load_map, the front door every trg tool uses:
// one point per known cell at its centre and height (for a point cloud: the ground the loader
// found, at ~resolution). Parameters and use: docs/ros.md, "Trying the node without a robot".
#include <ros/ros.h>

#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/PointField.h>

#include <algorithm>
#include <cmath>
#include <exception>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "ros_adapter/adapter.hpp"
#include "trg/load_map.hpp"

namespace {

template <class T>
void read_param(const ros::NodeHandle& pnh, const std::string& name, T& field) {
  if (pnh.hasParam(name) && !pnh.getParam(name, field))
    throw std::invalid_argument("parameter ~" + name + " has the wrong type");
}

sensor_msgs::PointCloud2 cloud_message(const trg::ElevationMap& map, bool float64, const std::string& frame) {
  trg::ros_adapter::CloudLayout l;
  sensor_msgs::PointCloud2 msg;
  msg.data = trg::ros_adapter::cloud_of_map(map, float64, &l);
  msg.header.frame_id = frame;
  msg.height = 1;
  msg.width = l.width;
  msg.point_step = l.point_step;
  msg.row_step = l.row_step;
  msg.is_bigendian = l.big_endian;
  msg.is_dense = true;  // only known cells
  const char* names[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    sensor_msgs::PointField f;
    f.name = names[k];
    f.offset = l.offset[k];
    f.datatype = l.datatype[k];
    f.count = 1;
    msg.fields.push_back(f);
  }
  return msg;
}

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "trg_publish_cloud");
  ros::NodeHandle nh, pnh("~");
  std::string file, frame = "map", precision = "auto";
  double resolution = 0.0, rate = 0.0;
  std::vector<double> z_range;
  int band = 0;
  sensor_msgs::PointCloud2 msg;
  try {
    read_param(pnh, "file", file);
    read_param(pnh, "frame_id", frame);
    read_param(pnh, "resolution", resolution);
    read_param(pnh, "z_range", z_range);
    read_param(pnh, "band", band);
    read_param(pnh, "rate", rate);
    read_param(pnh, "precision", precision);
    if (file.empty()) throw std::invalid_argument("parameter ~file (a GeoTIFF, PCD or PLY) is required");
    if (frame.empty()) throw std::invalid_argument("parameter ~frame_id must not be empty");
    if (!(std::isfinite(rate) && rate >= 0.0 && rate <= 100.0))
      throw std::invalid_argument("parameter ~rate must be in [0, 100] Hz (0: publish once, latched)");
    if (precision != "auto" && precision != "float32" && precision != "float64")
      throw std::invalid_argument("parameter ~precision must be auto, float32 or float64, got '" + precision + "'");
    trg::io::MapLoadOptions lo;
    if (resolution != 0.0) lo.resolution = resolution;
    else if (trg::io::map_kind_of(file) == trg::io::MapKind::PointCloud) lo.resolution = 0.1;
    if (z_range.size() == 2) lo.z_range = std::pair{z_range[0], z_range[1]};
    else if (!z_range.empty()) throw std::invalid_argument("parameter ~z_range must be [z_min, z_max]");
    if (band != 0) lo.band = band;
    const trg::io::LoadedMap loaded = trg::io::load_map(file, lo);  // IoError naming the file and what to change
    for (const std::string& n : loaded.notes) ROS_INFO("trg_publish_cloud: %s", n.c_str());
    const trg::ElevationMap& m = loaded.map;
    // float32 holds about 7 digits: projected coordinates (UTM: 1e5 - 1e7 m) need float64
    const double extent = std::max({std::abs(m.x_min()), std::abs(m.x_max()), std::abs(m.y_min()), std::abs(m.y_max())});
    const bool f64 = precision == "float64" || (precision == "auto" && extent >= 1e5);
    msg = cloud_message(m, f64, frame);
    ROS_INFO("trg_publish_cloud: '%s': %u points (%d x %d cells at %.3f m, x [%.2f, %.2f] y [%.2f, %.2f]) as %s in frame '%s' "
             "on '%s', %s",
             file.c_str(), msg.width, m.cols(), m.rows(), m.resolution(), m.x_min(), m.x_max(), m.y_min(), m.y_max(),
             f64 ? "float64" : "float32", frame.c_str(), nh.resolveName("map_cloud").c_str(),
             rate > 0.0 ? ("at " + std::to_string(rate) + " Hz").c_str() : "once, latched");
  } catch (const std::exception& e) {
    ROS_FATAL("trg_publish_cloud: %s", e.what());
    return 1;
  }
  ros::Publisher pub = nh.advertise<sensor_msgs::PointCloud2>("map_cloud", 1, rate == 0.0);
  if (rate == 0.0) {
    msg.header.stamp = ros::Time::now();
    pub.publish(msg);
    ros::spin();  // latched: late subscribers get it too
    return 0;
  }
  ros::Rate r(rate);
  while (ros::ok()) {
    msg.header.stamp = ros::Time::now();
    pub.publish(msg);
    ros::spinOnce();
    r.sleep();
  }
  return 0;
}
