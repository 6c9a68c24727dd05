#include "clearcert/sumo/vehicle_types.hpp"

#include <expat.h>

#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "clearcert/error.hpp"

namespace clearcert::sumo {
namespace {

struct Reader {
  std::string file;
  std::map<std::string, Box> types;
  std::exception_ptr error;
  XML_Parser parser = nullptr;
};

double dimension(const Reader& r, const std::string& id, const char* key, const char* value) {
  double v = 0;
  const char* end = value ? value + std::strlen(value) : nullptr;
  const std::string field = r.file + ": vType '" + id + "'." + key;
  if (!value) throw InvalidArgument(field, "must be given (the recording's boxes come from it)");
  const auto [ptr, ec] = std::from_chars(value, end, v);
  if (ec != std::errc() || ptr != end || !std::isfinite(v) || v <= 0) {
    throw InvalidArgument(field, "must be a positive number, got '" + std::string(value) + "'");
  }
  return v;
}

void on_start(void* user, const XML_Char* name, const XML_Char** attributes) {
  auto& r = *static_cast<Reader*>(user);
  if (r.error || std::strcmp(name, "vType") != 0) return;
  try {
    const char *id = nullptr, *length = nullptr, *width = nullptr;
    for (auto a = attributes; *a; a += 2) {
      if (std::strcmp(a[0], "id") == 0)
        id = a[1];
      else if (std::strcmp(a[0], "length") == 0)
        length = a[1];
      else if (std::strcmp(a[0], "width") == 0)
        width = a[1];
    }
    if (!id) throw InvalidArgument(r.file + ": vType.id", "must be given");
    r.types[id] = Box{dimension(r, id, "length", length), dimension(r, id, "width", width)};
  } catch (...) {
    r.error = std::current_exception();
    XML_StopParser(r.parser, XML_FALSE);
  }
}

}  // namespace

std::map<std::string, Box> load_vehicle_types(const std::filesystem::path& additional_file) {
  std::ifstream in(additional_file, std::ios::binary);
  if (!in) throw std::runtime_error(additional_file.string() + ": cannot read");
  std::stringstream text;
  text << in.rdbuf();
  const std::string xml = text.str();

  Reader r;
  r.file = additional_file.string();
  r.parser = XML_ParserCreate(nullptr);
  XML_SetUserData(r.parser, &r);
  XML_SetStartElementHandler(r.parser, on_start);
  const auto status = XML_Parse(r.parser, xml.data(), static_cast<int>(xml.size()), XML_TRUE);
  const XML_LChar* error = XML_ErrorString(XML_GetErrorCode(r.parser));  // null: no error
  const std::string message = error ? error : "";
  const auto line = XML_GetCurrentLineNumber(r.parser);
  XML_ParserFree(r.parser);
  if (r.error) std::rethrow_exception(r.error);
  if (status != XML_STATUS_OK) {
    throw std::runtime_error(r.file + ":" + std::to_string(line) + ": " + message);
  }
  if (r.types.empty()) throw InvalidArgument(r.file, "defines no vType");
  return r.types;
}

}  // namespace clearcert::sumo
