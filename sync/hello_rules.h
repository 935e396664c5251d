// The join rules a Hello must pass (protocol version, cluster, node name,
// "already connected", tiles), shared by MasterCore's two checks. Every
// refusal is kRefused with the reason the node is told; names a peer sent are
// echoed cut short, so a Refuse always fits in one message.
// Thread safety: pure.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "config/config.h"
#include "config/result.h"
#include "sync/protocol.h"

namespace wallsync::sync {

// `connected(id)` says whether a node is already in the cluster.
template <typename Connected>
inline Result<config::NodeId> check_hello_rules(const config::Config& c, const msg::Hello& hello,
                                                Connected connected) {
  auto refuse = [](std::string why) { return make_error(ErrorCode::kRefused, std::move(why)); };
  auto peer = [](const std::string& name) { return name.size() <= 64 ? name : name.substr(0, 64) + "..."; };
  if (hello.protocol_version != kProtocolVersion)
    return refuse("protocol version " + std::to_string(hello.protocol_version) + " is not supported (master speaks " +
                  std::to_string(kProtocolVersion) + ")");
  if (hello.cluster != c.cluster.name)
    return refuse("cluster '" + peer(hello.cluster) + "' is not this cluster ('" + c.cluster.name + "')");
  const auto id = c.find_node(hello.node_name);
  if (!id) return refuse("unknown node '" + peer(hello.node_name) + "'");
  if (connected(*id)) return refuse("node '" + hello.node_name + "' is already connected");
  std::vector<std::string> want;
  for (const auto t : c.node(*id).tiles) want.push_back(c.tile(t).name);
  if (hello.tiles != want) {
    std::string list;
    for (const auto& t : want) list += (list.empty() ? "" : ",") + t;
    return refuse("node '" + hello.node_name + "' must drive tiles [" + list + "]");
  }
  return *id;
}

}  // namespace wallsync::sync
