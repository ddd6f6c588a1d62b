// The OpenAPI document against the server's own route table
// (HttpServer::routes()): the same routes and methods, the same statuses per
// route, the same operationIds, roles, query parameters and request bodies;
// every error is problem+json; every $ref resolves. Read from the embedded
// copy, which must equal docs/api/openapi.yaml.
#include "fleetpick/server/openapi.h"

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>
#include <string>

#include "fleetpick/dwell/policy.h"
#include "fleetpick/server/event_hub.h"
#include "fleetpick/server/http_server.h"

namespace fleetpick::server {
namespace {

// Parsed once; tests only read it.
const YAML::Node& document() {
  static const YAML::Node doc = YAML::Load(std::string(openapi_document()));
  return doc;
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

// Follows "#/a/b" within the document.
YAML::Node resolve(const YAML::Node& root, const YAML::Node& node) {
  if (!node.IsMap() || !node["$ref"]) return node;
  const std::string ref = node["$ref"].as<std::string>();
  EXPECT_EQ(ref.rfind("#/", 0), 0u) << ref;
  YAML::Node at;
  at.reset(root);  // reset(), not =: assigning a Node writes through it
  std::stringstream parts(ref.substr(2));
  std::string part;
  while (std::getline(parts, part, '/')) {
    const YAML::Node& current = at;  // const lookups never add a key
    const YAML::Node next = current[part];
    if (!current.IsMap() || !next) return YAML::Node();
    at.reset(next);
  }
  return at;
}

YAML::Node operation(const YAML::Node& doc, const RouteSpec& route) {
  return doc["paths"][route.path][lower(route.method)];
}

const std::set<std::string> kMethods = {"get",     "put",  "post",  "delete",
                                        "options", "head", "patch", "trace"};

TEST(OpenApi, EmbeddedDocumentIsDocsApiOpenapiYaml) {
  std::ifstream in(std::string(FLEETPICK_SOURCE_DIR) + "/docs/api/openapi.yaml", std::ios::binary);
  ASSERT_TRUE(in) << "docs/api/openapi.yaml";
  std::ostringstream text;
  text << in.rdbuf();
  EXPECT_EQ(text.str(), std::string(openapi_document()))
      << "the binary embeds a stale copy: rebuild";
}

TEST(OpenApi, IsOpenApi31) {
  const YAML::Node& doc = document();
  EXPECT_EQ(doc["openapi"].as<std::string>().rfind("3.1.", 0), 0u);
  EXPECT_TRUE(doc["info"]["title"]);
  EXPECT_TRUE(doc["info"]["version"]);
  EXPECT_EQ(doc["components"]["securitySchemes"]["bearer"]["scheme"].as<std::string>(), "bearer");
}

TEST(OpenApi, RouteTableIsWellFormed) {
  std::set<std::pair<std::string, std::string>> seen;
  for (const RouteSpec& route : HttpServer::routes()) {
    EXPECT_TRUE(seen.insert({route.method, route.path}).second)
        << route.method << " " << route.path;
    EXPECT_TRUE(std::is_sorted(route.statuses.begin(), route.statuses.end())) << route.path;
    EXPECT_TRUE(std::binary_search(route.statuses.begin(), route.statuses.end(), 500))
        << route.path;
    if (route.roles != 0) {
      EXPECT_TRUE(std::binary_search(route.statuses.begin(), route.statuses.end(), 401))
          << route.path;
    }
  }
  EXPECT_GE(HttpServer::routes().size(), 20u);
}

TEST(OpenApi, DocumentsExactlyTheServersRoutes) {
  const YAML::Node& doc = document();
  std::set<std::string> documented, served;
  for (const auto& path : doc["paths"]) {
    for (const auto& member : path.second) {
      const std::string key = member.first.as<std::string>();
      if (kMethods.count(key)) documented.insert(key + " " + path.first.as<std::string>());
    }
  }
  for (const RouteSpec& route : HttpServer::routes())
    served.insert(lower(route.method) + " " + route.path);
  EXPECT_EQ(documented, served);
}

TEST(OpenApi, DocumentsExactlyTheStatusesEachRouteCanAnswer) {
  const YAML::Node& doc = document();
  for (const RouteSpec& route : HttpServer::routes()) {
    const YAML::Node op = operation(doc, route);
    ASSERT_TRUE(op) << route.method << " " << route.path;
    std::vector<int> documented;
    for (const auto& response : op["responses"])
      documented.push_back(std::stoi(response.first.as<std::string>()));
    std::sort(documented.begin(), documented.end());
    EXPECT_EQ(documented, route.statuses) << route.method << " " << route.path;
  }
}

TEST(OpenApi, OperationIdsRolesAndSecurityMatch) {
  const YAML::Node& doc = document();
  std::set<std::string> ids;
  for (const RouteSpec& route : HttpServer::routes()) {
    const YAML::Node op = operation(doc, route);
    ASSERT_TRUE(op) << route.path;
    EXPECT_EQ(op["operationId"].as<std::string>(), route.operation_id) << route.path;
    EXPECT_TRUE(ids.insert(route.operation_id).second);
    std::set<std::string> documented_roles, roles;
    for (const auto& r : op["x-fleetpick-roles"]) documented_roles.insert(r.as<std::string>());
    if (route.roles != 0) {
      for (const Role role : {Role::kWms, Role::kPicker, Role::kViewer, Role::kAdmin}) {
        if (role_allows(route.roles, role)) roles.insert(std::string(to_string(role)));
      }
    }
    EXPECT_EQ(documented_roles, roles) << route.path;
    // Public routes override the document's bearer requirement with [].
    const bool public_in_doc =
        op["security"] && op["security"].IsSequence() && op["security"].size() == 0;
    EXPECT_EQ(public_in_doc, route.roles == 0) << route.path;
  }
}

TEST(OpenApi, RequestBodiesMatch) {
  const YAML::Node& doc = document();
  for (const RouteSpec& route : HttpServer::routes()) {
    const YAML::Node op = operation(doc, route);
    const YAML::Node body = op["requestBody"];
    EXPECT_EQ(static_cast<bool>(body), route.body) << route.path;
    if (!body) continue;
    EXPECT_EQ(body["required"].as<bool>(), !route.body_optional) << route.path;
    EXPECT_TRUE(body["content"]["application/json"]["schema"]) << route.path;
  }
}

TEST(OpenApi, ErrorResponsesAreProblemJsonAndSuccessesHaveContent) {
  const YAML::Node& doc = document();
  for (const RouteSpec& route : HttpServer::routes()) {
    for (const auto& entry : operation(doc, route)["responses"]) {
      const int status = std::stoi(entry.first.as<std::string>());
      const YAML::Node response = resolve(doc, entry.second);
      ASSERT_TRUE(response.IsMap()) << route.path << " " << status;
      EXPECT_TRUE(response["description"]) << route.path << " " << status;
      if (status >= 400) {
        const YAML::Node schema =
            resolve(doc, response["content"]["application/problem+json"]["schema"]);
        ASSERT_TRUE(schema.IsMap()) << route.path << " " << status << ": not problem+json";
        EXPECT_EQ(schema["required"].size(), 5u);
      } else if (status != 204 && status != 304) {
        EXPECT_TRUE(response["content"]) << route.path << " " << status;
      }
    }
  }
}

// The names of the route's parameters `in` (path, query, header), from the
// path item's list and the operation's.
std::multiset<std::string> declared_parameters(const YAML::Node& doc, const RouteSpec& route,
                                               const std::string& in) {
  std::multiset<std::string> names;
  for (const YAML::Node& list :
       {doc["paths"][route.path]["parameters"], operation(doc, route)["parameters"]}) {
    for (const auto& p : list) {
      const YAML::Node param = resolve(doc, p);
      if (param["in"].as<std::string>() == in) names.insert(param["name"].as<std::string>());
    }
  }
  return names;
}

TEST(OpenApi, PathParametersAreDeclared) {
  const YAML::Node& doc = document();
  for (const RouteSpec& route : HttpServer::routes()) {
    std::set<std::string> in_template;
    for (size_t open = route.path.find('{'); open != std::string::npos;
         open = route.path.find('{', open + 1)) {
      in_template.insert(route.path.substr(open + 1, route.path.find('}', open) - open - 1));
    }
    const std::multiset<std::string> names = declared_parameters(doc, route, "path");
    const std::set<std::string> declared(names.begin(), names.end());
    EXPECT_EQ(declared, in_template) << route.path;
  }
}

// The server refuses every query parameter a route does not list
// (RouteSpec::query), so a parameter documented but not listed would be
// refused, and one listed but not documented would be a secret.
TEST(OpenApi, QueryParametersAreExactlyTheOnesEachRouteTakes) {
  const YAML::Node& doc = document();
  size_t routes_with_query = 0;
  for (const RouteSpec& route : HttpServer::routes()) {
    const std::multiset<std::string> documented = declared_parameters(doc, route, "query");
    const std::multiset<std::string> served(route.query.begin(), route.query.end());
    EXPECT_EQ(served, documented) << route.method << " " << route.path;
    if (!served.empty()) ++routes_with_query;
  }
  // Not vacuous: the document declares query parameters on some routes.
  EXPECT_GE(routes_with_query, 3u);
}

TEST(OpenApi, EveryRefResolves) {
  const YAML::Node& doc = document();
  int refs = 0;
  std::function<void(const YAML::Node&, const std::string&)> walk = [&](const YAML::Node& node,
                                                                        const std::string& where) {
    if (node.IsMap()) {
      if (node["$ref"]) {
        ++refs;
        EXPECT_TRUE(resolve(doc, node).IsDefined() && !resolve(doc, node).IsNull())
            << where << ": " << node["$ref"].as<std::string>();
      }
      for (const auto& kv : node) walk(kv.second, where + "/" + kv.first.as<std::string>());
    } else if (node.IsSequence()) {
      for (size_t i = 0; i < node.size(); ++i) walk(node[i], where + "/" + std::to_string(i));
    }
  };
  walk(doc, "");
  EXPECT_GT(refs, 100);
}

TEST(OpenApi, SkipRuleEnumIsThePolicysRuleNames) {
  const YAML::Node values = document()["components"]["schemas"]["SkipRule"]["enum"];
  std::set<std::string> names;
  for (const auto& v : values) {
    names.insert(v.as<std::string>());
    EXPECT_TRUE(parse_next_item_rule(v.as<std::string>()).ok()) << v.as<std::string>();
  }
  for (int i = 0; i <= static_cast<int>(NextItemRule::kExpectedGain); ++i) {
    EXPECT_TRUE(names.count(std::string(to_string(static_cast<NextItemRule>(i))))) << i;
  }
}

TEST(OpenApi, EveryEventTypeHasItsSchema) {
  const YAML::Node schemas = document()["components"]["schemas"];
  for (int i = 0; i < kEventKindCount; ++i) {
    // snapshot -> SnapshotEvent, pick_confirmed -> PickConfirmedEvent
    std::string name;
    bool upper = true;
    for (const char c : to_string(static_cast<EventKind>(i))) {
      if (c == '_') {
        upper = true;
        continue;
      }
      name += upper ? static_cast<char>(std::toupper(static_cast<unsigned char>(c))) : c;
      upper = false;
    }
    EXPECT_TRUE(schemas[name + "Event"]) << name << "Event";
  }
  EXPECT_TRUE(schemas["DroppedEvent"]);
}

}  // namespace
}  // namespace fleetpick::server
