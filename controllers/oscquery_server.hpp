#pragma once
// OSCQuery: the OSC address space described as JSON over HTTP (libmicrohttpd,
// a thread of its own, on 127.0.0.1 only), so a client (Open Stage Control,
// Chataigne, TouchOSC's editor...) discovers the parameters. GET / gives the
// tree; GET /cubism/mosaic/zoom one node; ?ATTRIBUTE one attribute of it
// (?VALUE, ?RANGE ...); ?HOST_INFO the server's description.
//
// Each parameter is the node /cubism/[b/]<style>/<param>: TYPE "f", RANGE
// {MIN 0, MAX 1} and VALUE in 0..1, as the OSC server reads and the feedback
// sends it, ACCESS 3 (read and write), DESCRIPTION; its child "raw" is the
// same parameter in its own units (TYPE "f", or "i" for an integer, a
// boolean or a choice; RANGE its own). The actions (style, preset, freeze,
// tap, subscribe) are write-only nodes (ACCESS 2). Values are served from a
// copy the frame loop makes at a frame boundary (publish(), under a lock,
// no allocation), never from the live ParamSet.
#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

#include "live/param_set.hpp"

struct MHD_Daemon;

namespace cubism::controllers {

class OscQueryServer {
 public:
  // The parameters' declarations are read here (they never change after start-up).
  explicit OscQueryServer(const live::ParamSet& params);
  ~OscQueryServer();
  OscQueryServer(const OscQueryServer&) = delete;
  OscQueryServer& operator=(const OscQueryServer&) = delete;

  // Serves on 127.0.0.1:`port` (0: a free one). `osc_ip`, `osc_port`: the OSC
  // server the tree describes (HOST_INFO). "" or one line naming what is wrong.
  std::string start(int port, const std::string& osc_ip, int osc_port);
  void stop();
  int port() const { return port_; }

  // Frame loop: the values now (a copy under the lock; no allocation).
  void publish(const live::ParamSet& params);

  // The answer to GET `path` with the query's first key `query` ("" for
  // none): an HTTP status and a JSON body (callable without a server: tests).
  int answer(const std::string& path, const std::string& query, std::string& body) const;

 private:
  const live::ParamSet& params_;  // its declarations only
  MHD_Daemon* daemon_ = nullptr;
  int port_ = 0;
  std::string osc_ip_;
  int osc_port_ = 0;
  mutable std::mutex mutex_;
  std::vector<double> values_;  // under mutex_
};

}  // namespace cubism::controllers
