#include "tests/server/yaml_json.h"

#include <yaml.h>

#include <cstdio>
#include <memory>
#include <stdexcept>

namespace skinmap::testing {
namespace {

nlohmann::json convert(yaml_document_t* doc, yaml_node_t* node, int depth) {
  if (node == nullptr || depth > 200) throw std::runtime_error("YAML: missing node or nesting too deep");
  switch (node->type) {
    case YAML_SCALAR_NODE:
      return std::string(reinterpret_cast<const char*>(node->data.scalar.value), node->data.scalar.length);
    case YAML_SEQUENCE_NODE: {
      nlohmann::json array = nlohmann::json::array();
      for (yaml_node_item_t* item = node->data.sequence.items.start; item < node->data.sequence.items.top; ++item) {
        array.push_back(convert(doc, yaml_document_get_node(doc, *item), depth + 1));
      }
      return array;
    }
    case YAML_MAPPING_NODE: {
      nlohmann::json object = nlohmann::json::object();
      for (yaml_node_pair_t* pair = node->data.mapping.pairs.start; pair < node->data.mapping.pairs.top; ++pair) {
        const nlohmann::json key = convert(doc, yaml_document_get_node(doc, pair->key), depth + 1);
        if (!key.is_string()) throw std::runtime_error("YAML: a mapping key is not a scalar");
        if (object.contains(key.get<std::string>())) {
          throw std::runtime_error("YAML: duplicate key " + key.get<std::string>());
        }
        object[key.get<std::string>()] = convert(doc, yaml_document_get_node(doc, pair->value), depth + 1);
      }
      return object;
    }
    default:
      return nullptr;
  }
}

}  // namespace

nlohmann::json read_yaml_as_json(const std::filesystem::path& path) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> file(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!file) throw std::runtime_error("cannot open " + path.string());
  yaml_parser_t parser;
  yaml_parser_initialize(&parser);
  yaml_parser_set_input_file(&parser, file.get());
  yaml_document_t doc;
  if (!yaml_parser_load(&parser, &doc)) {
    const std::string why = std::string(parser.problem ? parser.problem : "unknown problem") + " at line " +
                            std::to_string(parser.problem_mark.line + 1);
    yaml_parser_delete(&parser);
    throw std::runtime_error("YAML " + path.string() + ": " + why);
  }
  nlohmann::json result;
  try {
    result = convert(&doc, yaml_document_get_root_node(&doc), 0);
  } catch (...) {
    yaml_document_delete(&doc);
    yaml_parser_delete(&parser);
    throw;
  }
  yaml_document_delete(&doc);
  yaml_parser_delete(&parser);
  return result;
}

}  // namespace skinmap::testing
