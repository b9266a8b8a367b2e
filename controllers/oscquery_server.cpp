#include "controllers/oscquery_server.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <cstring>

#ifndef CUBISM_WITH_OSC
#error "CUBISM_WITH_OSC (0 or 1) comes from CMakeLists.txt"
#endif
#if CUBISM_WITH_OSC
#include <microhttpd.h>
#endif
#include <nlohmann/json.hpp>

#include "capture/built_without.hpp"
#include "controllers/osc_feedback.hpp"

namespace cubism::controllers {

namespace {

using nlohmann::json;

#if CUBISM_WITH_OSC
// The first key of the query string (?HOST_INFO, ?VALUE ...): "" when none.
MHD_Result first_key(void* out, MHD_ValueKind, const char* key, const char*) {
  auto* first = static_cast<std::string*>(out);
  if (first->empty() && key) first->assign(key, strnlen(key, 64));
  return MHD_NO;  // one is enough
}

MHD_Result on_request(void* self, MHD_Connection* connection, const char* url, const char* method, const char*,
                      const char*, std::size_t* upload_size, void**) {
  if (std::strcmp(method, "GET") != 0 && std::strcmp(method, "HEAD") != 0) {
    if (upload_size) *upload_size = 0;
    static const char refused[] = "{\"error\": \"only GET\"}";
    MHD_Response* response = MHD_create_response_from_buffer(sizeof refused - 1, const_cast<char*>(refused), MHD_RESPMEM_PERSISTENT);
    const MHD_Result queued = MHD_queue_response(connection, MHD_HTTP_METHOD_NOT_ALLOWED, response);
    MHD_destroy_response(response);
    return queued;
  }
  std::string query;
  MHD_get_connection_values(connection, MHD_GET_ARGUMENT_KIND, first_key, &query);
  std::string body;
  const int status = static_cast<const OscQueryServer*>(self)->answer(url ? url : "/", query, body);
  MHD_Response* response = MHD_create_response_from_buffer(body.size(), body.data(), MHD_RESPMEM_MUST_COPY);
  if (!response) return MHD_NO;
  MHD_add_response_header(response, "Content-Type", "application/json");
  MHD_add_response_header(response, "Access-Control-Allow-Origin", "*");  // browser-based clients
  const MHD_Result queued = MHD_queue_response(connection, static_cast<unsigned>(status), response);
  MHD_destroy_response(response);
  return queued;
}

// The container node at `path` ("/cubism/mosaic"), made on the way.
#endif

json& container(json& root, const std::string& path) {
  json* node = &root;
  std::string full;
  for (std::size_t start = 1; start < path.size();) {
    const std::size_t slash = std::min(path.find('/', start), path.size());
    const std::string part = path.substr(start, slash - start);
    full += "/" + part;
    json& child = (*node)["CONTENTS"][part];
    if (!child.contains("FULL_PATH")) {
      child["FULL_PATH"] = full;
      child["ACCESS"] = 0;
    }
    node = &child;
    start = slash + 1;
  }
  return *node;
}

void action(json& root, const std::string& path, const char* type, const char* description) {
  json& node = container(root, path);
  if (*type) node["TYPE"] = type;
  node["ACCESS"] = 2;
  node["DESCRIPTION"] = description;
}

}  // namespace

OscQueryServer::OscQueryServer(const live::ParamSet& params) : params_(params), values_(params.size(), 0.0) {
  for (std::size_t i = 0; i < values_.size(); ++i) values_[i] = params.value(static_cast<live::ParamId>(i));
}

OscQueryServer::~OscQueryServer() { stop(); }

#if CUBISM_WITH_OSC
std::string OscQueryServer::start(int port, const std::string& osc_ip, int osc_port) {
  stop();
  if (!(port >= 0 && port <= 65535)) return "--oscquery-port " + std::to_string(port) + ": must be 0..65535 (or -1: none)";
  osc_ip_ = osc_ip;
  osc_port_ = osc_port;
  sockaddr_in where{};
  where.sin_family = AF_INET;
  where.sin_port = htons(static_cast<std::uint16_t>(port));
  where.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  // Its own thread, a few connections at a time, each at most 5 s: a client that floods or stalls harms no one else.
  daemon_ = MHD_start_daemon(MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_POLL, static_cast<std::uint16_t>(port), nullptr,
                             nullptr, &on_request, this, MHD_OPTION_SOCK_ADDR, &where, MHD_OPTION_CONNECTION_LIMIT,
                             16u, MHD_OPTION_CONNECTION_TIMEOUT, 5u, MHD_OPTION_END);
  if (!daemon_)
    return "OSCQuery: cannot listen on 127.0.0.1:" + std::to_string(port) + " (in use? --oscquery-port 0 takes a free one)";
  const MHD_DaemonInfo* info = MHD_get_daemon_info(daemon_, MHD_DAEMON_INFO_BIND_PORT);
  port_ = info ? info->port : port;
  return "";
}

void OscQueryServer::stop() {
  if (daemon_) MHD_stop_daemon(daemon_);
  daemon_ = nullptr;
}
#else
// Built without libmicrohttpd (CUBISM_WITH_OSC=OFF): nothing is served; answer() still works.
std::string OscQueryServer::start(int port, const std::string&, int) {
  return "--oscquery-port " + std::to_string(port) + ": " + capture::built_without("libmicrohttpd", "CUBISM_WITH_OSC");
}

void OscQueryServer::stop() {}
#endif

void OscQueryServer::publish(const live::ParamSet& params) {
  std::lock_guard lock(mutex_);
  for (std::size_t i = 0; i < values_.size() && i < params.size(); ++i) values_[i] = params.value(static_cast<live::ParamId>(i));
}

int OscQueryServer::answer(const std::string& path, const std::string& query, std::string& body) const {
  if (query == "HOST_INFO") {
    const json info = {
        {"NAME", "cubism"},
        {"OSC_IP", osc_ip_},
        {"OSC_PORT", osc_port_},
        {"OSC_TRANSPORT", "UDP"},
        {"EXTENSIONS",
         {{"ACCESS", true}, {"VALUE", true}, {"RANGE", true}, {"DESCRIPTION", true}, {"TYPE", true},
          {"FULL_PATH", true}, {"CONTENTS", true}, {"UNIT", false}, {"TAGS", false}, {"LISTEN", false},
          {"PATH_CHANGED", false}, {"CLIPMODE", false}, {"CRITICAL", false}, {"OVERLOADS", false},
          {"EXTENDED_TYPE", false}, {"HTML", false}}}};
    body = info.dump();
    return 200;
  }
  std::vector<double> values;
  {
    std::lock_guard lock(mutex_);
    values = values_;
  }
  json root = {{"FULL_PATH", "/"}, {"ACCESS", 0}, {"DESCRIPTION", "cubism, a live video instrument"}};
  for (std::size_t i = 0; i < values.size(); ++i) {
    const auto id = static_cast<live::ParamId>(i);
    const live::ParamSpec& spec = params_.spec(id);
    json& node = container(root, osc_address_of(spec.name));
    node["TYPE"] = "f";
    node["ACCESS"] = 3;
    node["RANGE"] = json::array({{{"MIN", 0.0}, {"MAX", 1.0}}});
    node["VALUE"] = json::array({params_.to_control(id, values[i])});
    std::string description = spec.description;
    if (!spec.unit.empty()) description += " (" + spec.unit + ")";
    if (!spec.choices.empty()) {
      description += ": ";
      for (std::size_t c = 0; c < spec.choices.size(); ++c) description += (c ? ", " : "") + spec.choices[c];
    }
    node["DESCRIPTION"] = description + " (0..1 of its range; /raw in its own units)";
    json& raw = node["CONTENTS"]["raw"];
    raw["FULL_PATH"] = node["FULL_PATH"].get<std::string>() + "/raw";
    raw["TYPE"] = spec.type == live::ParamType::real ? "f" : "i";
    raw["ACCESS"] = 3;
    raw["RANGE"] = json::array({{{"MIN", spec.usable_min}, {"MAX", spec.usable_max}}});  // the travel the ring can show
    raw["VALUE"] = json::array({values[i]});
    raw["DESCRIPTION"] = description;
  }
  action(root, "/cubism/style", "s", "switch layer a's style (a name; empty: the next)");
  action(root, "/cubism/b/style", "s", "switch layer b's style");
  action(root, "/cubism/preset", "s", "recall a preset of the active style");
  action(root, "/cubism/freeze", "i", "freeze (1) or release (0) the time");
  action(root, "/cubism/tap", "", "tap the tempo");
  action(root, "/cubism/reseed", "", "a new seed for the active style's random choices");
  action(root, "/cubism/b/reseed", "", "a new seed for layer b's style");
  action(root, "/cubism/input", "s", "an input bank: show input N or the one of that name");
  action(root, "/cubism/b/input", "s", "an input bank: lay input N (or NAME) over the shown one as layer b");
  action(root, "/cubism/cue", "s", "an input bank: mark the input to come");
  action(root, "/cubism/play", "", "--transport: play the clip");
  action(root, "/cubism/pause", "", "--transport: pause the clip");
  action(root, "/cubism/restart", "", "--transport: back to the loop's start");
  action(root, "/cubism/cue_point", "i", "--transport: set cue point 0..7 at the play position");
  action(root, "/cubism/jump", "i", "--transport: jump to cue point 0..7");
  action(root, "/cubism/subscribe", "i", "send every value to the sender (at the port given, else its own) from now on");
  action(root, "/cubism/unsubscribe", "i", "stop sending values to the sender");

  // The node asked for.
  const json* node = &root;
  for (std::size_t start = 1; start < path.size();) {
    const std::size_t slash = std::min(path.find('/', start), path.size());
    const std::string part = path.substr(start, slash - start);
    start = slash + 1;
    if (part.empty()) continue;
    if (!node->contains("CONTENTS") || !(*node)["CONTENTS"].contains(part)) {
      body = json{{"error", "no such node"}}.dump();
      return 404;
    }
    node = &(*node)["CONTENTS"][part];
  }
  if (query.empty()) {
    body = node->dump();
    return 200;
  }
  if (!node->contains(query)) {
    body.clear();
    return 204;  // the spec: an attribute the node does not have
  }
  body = json{{query, (*node)[query]}}.dump();
  return 200;
}

}  // namespace cubism::controllers
