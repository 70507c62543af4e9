#include "daq/auth.h"

#include <boost/asio/ip/address.hpp>
#include <fmt/format.h>
#include <ifaddrs.h>
#include <netdb.h>
#include <netinet/in.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <fstream>

#include "libradar/base/errors.h"

namespace radar::daq {

bool tokens_equal(std::string_view given, std::string_view expected) {
  // volatile: the compiler may not turn the loop into an early-exit memcmp.
  volatile unsigned char diff = given.size() == expected.size() ? 0 : 1;
  const std::size_t n = std::max(given.size(), expected.size());
  for (std::size_t i = 0; i < n; ++i) {
    const unsigned char a = i < given.size() ? static_cast<unsigned char>(given[i]) : 0;
    const unsigned char b = i < expected.size() ? static_cast<unsigned char>(expected[i]) : 0;
    diff = diff | static_cast<unsigned char>(a ^ b);
  }
  return diff == 0;
}

std::string resolve_token(const std::string& flag, const std::string& file, std::vector<std::string>& warnings) {
  if (!flag.empty()) return flag;
  if (!file.empty()) {
    std::ifstream in(file);
    if (!in) throw ConfigError(fmt::format("--token-file = '{}': cannot be read", file));
    std::string line;
    std::getline(in, line);
    while (!line.empty() && std::isspace(static_cast<unsigned char>(line.back()))) line.pop_back();
    if (line.empty()) throw ConfigError(fmt::format("--token-file = '{}': its first line is empty", file));
    struct stat st {};
    if (::stat(file.c_str(), &st) == 0 && (st.st_mode & (S_IRWXG | S_IRWXO)))
      warnings.push_back(fmt::format("--token-file {}: readable by group or others (chmod 600 it)", file));
    return line;
  }
  const char* env = std::getenv("RADAR_TOKEN");
  return env ? env : "";
}

bool is_loopback_address(const std::string& address) {
  boost::system::error_code ec;
  auto a = boost::asio::ip::make_address(address, ec);
  if (ec) return false;
  if (a.is_v6() && a.to_v6().is_v4_mapped()) a = boost::asio::ip::make_address_v4(boost::asio::ip::v4_mapped, a.to_v6());
  return a.is_loopback();
}

std::string host_name_of(std::string_view host_header) {
  std::string h(host_header);
  if (!h.empty() && h.front() == '[') {
    const auto close = h.find(']');
    h = close == std::string::npos ? h.substr(1) : h.substr(1, close - 1);
  } else if (const auto colon = h.find(':'); colon != std::string::npos && h.find(':', colon + 1) == std::string::npos) {
    h = h.substr(0, colon);  // name:port; a bare IPv6 literal (two colons or more) keeps its colons
  }
  std::transform(h.begin(), h.end(), h.begin(), [](unsigned char c) { return std::tolower(c); });
  if (!h.empty() && h.back() == '.') h.pop_back();  // "localhost." is localhost
  return h;
}

namespace {

void add_interface_addresses(std::vector<std::string>& names) {
  ifaddrs* list = nullptr;
  if (::getifaddrs(&list) != 0) return;
  for (const ifaddrs* i = list; i; i = i->ifa_next) {
    if (!i->ifa_addr || (i->ifa_addr->sa_family != AF_INET && i->ifa_addr->sa_family != AF_INET6)) continue;
    char text[NI_MAXHOST];
    const socklen_t len = i->ifa_addr->sa_family == AF_INET ? sizeof(sockaddr_in) : sizeof(sockaddr_in6);
    if (::getnameinfo(i->ifa_addr, len, text, sizeof text, nullptr, 0, NI_NUMERICHOST) != 0) continue;
    std::string a = text;
    if (const auto scope = a.find('%'); scope != std::string::npos) a.resize(scope);  // fe80::1%eth0
    names.push_back(a);
  }
  ::freeifaddrs(list);
}

void add_host_names(std::vector<std::string>& names) {
  char host[256] = {};
  if (::gethostname(host, sizeof host - 1) != 0 || !host[0]) return;
  names.push_back(host);
  addrinfo hints{};
  hints.ai_flags = AI_CANONNAME;
  addrinfo* res = nullptr;
  if (::getaddrinfo(host, nullptr, &hints, &res) == 0) {
    if (res && res->ai_canonname) names.push_back(res->ai_canonname);
    ::freeaddrinfo(res);
  }
}

}  // namespace

std::vector<std::string> own_host_names(const std::string& bind_address, const std::vector<std::string>& extra) {
  std::vector<std::string> names = {"localhost", "127.0.0.1", "::1", bind_address};
  if (bind_address == "0.0.0.0" || bind_address == "::") add_interface_addresses(names);
  add_host_names(names);
  names.insert(names.end(), extra.begin(), extra.end());
  for (std::string& n : names) n = host_name_of(n.find(':') != std::string::npos && n.front() != '[' ? "[" + n + "]" : n);
  std::sort(names.begin(), names.end());
  names.erase(std::unique(names.begin(), names.end()), names.end());
  return names;
}

namespace {

std::string percent_decoded(std::string_view s) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '+') {
      out += ' ';
    } else if (s[i] == '%' && i + 2 < s.size() && std::isxdigit(static_cast<unsigned char>(s[i + 1])) &&
               std::isxdigit(static_cast<unsigned char>(s[i + 2]))) {
      out += static_cast<char>(std::stoi(std::string(s.substr(i + 1, 2)), nullptr, 16));
      i += 2;
    } else {
      out += s[i];
    }
  }
  return out;
}

// The value of `key` in "k1=v1<sep>k2=v2...", white space around each pair dropped.
std::string_view pair_value(std::string_view list, char sep, std::string_view key) {
  while (!list.empty()) {
    const auto end = list.find(sep);
    std::string_view pair = list.substr(0, end);
    list = end == std::string_view::npos ? std::string_view{} : list.substr(end + 1);
    while (!pair.empty() && pair.front() == ' ') pair.remove_prefix(1);
    if (pair.size() > key.size() && pair.substr(0, key.size()) == key && pair[key.size()] == '=')
      return pair.substr(key.size() + 1);
  }
  return {};
}

}  // namespace

std::string percent_encoded(std::string_view s) {
  std::string out;
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (std::isalnum(c) || c == '.' || c == '_' || c == '~' || c == '-') out += ch;
    else out += fmt::format("%{:02X}", c);
  }
  return out;
}

std::string_view target_path(std::string_view target) { return target.substr(0, target.find('?')); }

std::string request_token(std::string_view target, std::string_view cookie_header, std::string_view authorization) {
  if (const auto q = target.find('?'); q != std::string_view::npos)
    if (const auto v = pair_value(target.substr(q + 1), '&', "token"); !v.empty()) return percent_decoded(v);
  if (const auto v = pair_value(cookie_header, ';', "radar_token"); !v.empty()) return percent_decoded(v);
  constexpr std::string_view bearer = "Bearer ";
  if (authorization.size() > bearer.size() && authorization.substr(0, bearer.size()) == bearer)
    return std::string(authorization.substr(bearer.size()));
  return {};
}

}  // namespace radar::daq
