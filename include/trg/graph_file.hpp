// trg: prebuilt graphs on disk (save a built or managed TRG, load it instead of building).
// Part of the I/O layer (trg::io), not the core.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "trg/graph.hpp"
#include "trg/io.hpp"
#include "trg/manager.hpp"
#include "trg/params.hpp"
#include "trg/terrain.hpp"
#include "trg/zones.hpp"

namespace trg::io {

/// Version of the graph file format this build writes; it reads this version and older ones.
/// 2: the zones' signature (ZoneMask::signature) and the edges' avoid factors; a version 1 file
/// reads as built without zones.
inline constexpr std::uint32_t kGraphFileVersion = 2;

/// What identifies the map a graph was built on: grid, placement and a CRC-32 of the heights.
struct MapSignature {
  int rows = 0, cols = 0;
  double resolution = 0.0, x_min = 0.0, y_max = 0.0;
  std::int64_t known_cells = 0;
  std::uint32_t heights_crc32 = 0;

  static MapSignature of(const ElevationMap& map);
  bool operator==(const MapSignature&) const = default;
};

/// A graph as stored: the graph (exactly as it was, adjacency order and removed edge slots
/// included, so plans on it are the same as on the original), the parameters it was built with
/// and the map it was built on.
struct GraphFile {
  Graph graph;
  Params params;
  MapSignature map;
  std::string writer;                 ///< program and version that wrote the file
  std::uint32_t version = 0;          ///< format version of the file
  std::uint64_t zones = 0;            ///< signature of the zones it was built with (0: none)
  std::vector<std::string> warnings;  ///< parameters the file lacks or this build does not know
};

/// Called now and then (about every MB) during save_graph and load_graph with the share of the
/// work done, in [0, 1]; for a progress display. It may throw to abandon the work (a save then
/// leaves the earlier file as it was).
using FileProgress = std::function<void(double fraction)>;

/// Writes `graph` with the parameters and the signature of `map` to `path` (binary, see
/// docs/graph-file.md), atomically (AtomicFile). Throws IoError.
/// `zones_signature`: ZoneMask::signature() of the zones it was built with (0: none).
void save_graph(const std::string& path, const Graph& graph, const Params& params, const ElevationMap& map,
                const FileProgress& progress = {}, std::uint64_t zones_signature = 0);

/// Reads a graph file. Refuses, with an IoError naming the file and the problem, anything that
/// is not exactly a graph file this build can read: another program's file, a file from a newer
/// format version, a truncated file, one with a changed byte (CRC-32 of header and payload), or
/// one whose contents do not make a consistent graph. Never returns a partial graph. Reads the
/// file once, in chunks, checking the CRC as it goes; anything wrong inside a payload whose
/// checksum does not match is reported as the checksum mismatch.
GraphFile load_graph(const std::string& path, const FileProgress& progress = {});

/// The same from the file's bytes (`source` names it in messages); for tests and fuzzing.
GraphFile parse_graph(const std::string& bytes, const std::string& source = "graph");

/// Empty when `map` is the map the graph was built on, else a sentence saying what differs.
std::string map_mismatch(const MapSignature& saved, const ElevationMap& map);

/// A signature in brief: "200 x 200 cells at 0.2 m from (0, 40), 40000 known, heights CRC-32 1a2b3c4d".
std::string describe(const MapSignature& signature);

/// A graph file met a map other than the one it was built on (fit_graph_to_map).
class MapMismatchError : public IoError {
 public:
  using IoError::IoError;
};

/// What fit_graph_to_map did.
struct MapFit {
  bool same_map = true;  ///< the signatures match: nothing was checked or changed
  std::string mismatch;  ///< what differs (map_mismatch); empty when same_map
  RecheckStats recheck;  ///< what the re-check against the map dropped (only when !same_map)
};

/// The one rule for a graph file that meets a map (trg plan --graph, trg serve --graph, the
/// Python module's load_graph(map=...)). When `map` has the signature recorded in the file,
/// nothing changes. Otherwise the graph is refused with a MapMismatchError whose message names
/// the file, both signatures (describe) and what differs, unless `allow_mismatch`: then every
/// node and edge is re-checked against `map` with the file's parameters (recheck_graph: eq. 1
/// stability, the edge conditions and risk) and what fails there is dropped, so that no plan
/// crosses what this map has (a wall the other map lacked). `source` names the file. Throws
/// ParamError when the file's r_robot is below this map's resolution.
/// The same rule for zones: a file built with other zones than `zones` (nullptr: none; by
/// signature) is refused with a MapMismatchError naming both, unless `allow_mismatch`: then it
/// is re-checked against the map and the zones (nodes and edges they forbid are dropped; ground
/// a zone of the file kept free of nodes stays so) and file.zones becomes theirs.
MapFit fit_graph_to_map(GraphFile& file, const ElevationMap& map, bool allow_mismatch,
                        const std::string& source = "graph", const ZoneMask* zones = nullptr);

/// "without zones" or "with zones of signature 0123456789abcdef".
std::string describe_zones(std::uint64_t signature);

}  // namespace trg::io
