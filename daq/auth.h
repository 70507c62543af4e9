#pragma once
// Who may use `radar serve` (docs/protocol.md, "Who may connect"): the token, compared in
// constant time, read from a file or the environment rather than argv, and the names a
// server answers to (the Host check against DNS rebinding).
#include <string>
#include <string_view>
#include <vector>

namespace radar::daq {

// Every byte compared whatever the first difference, the length too: how long a refusal
// takes says nothing of how much of a guess was right.
bool tokens_equal(std::string_view given, std::string_view expected);

// The token from its three places, the first given of: `flag` (--token, visible in `ps`),
// the file `file` (--token-file: its first line, trailing white space dropped), the
// environment's RADAR_TOKEN. ConfigError naming --token-file for a file that cannot be read
// or is empty; a file readable by group or others is a warning line in `warnings`.
std::string resolve_token(const std::string& flag, const std::string& file, std::vector<std::string>& warnings);

// Whether `address` (a literal, IPv4 or IPv6, maybe IPv4-mapped) is a loopback address.
bool is_loopback_address(const std::string& address);

// The names and addresses a server bound to `bind_address` answers to in a Host header:
// localhost, the loopback literals, the bind address, this machine's host name and canonical
// name, and when the bind address is a wildcard (0.0.0.0, ::) every address of its
// interfaces; `extra` adds more (--allowed-host). Lower case.
std::vector<std::string> own_host_names(const std::string& bind_address, const std::vector<std::string>& extra);

// The name of a Host header's value: its port and an IPv6 literal's brackets dropped, lower case.
std::string host_name_of(std::string_view host_header);

// A request's token, from the first of: the target's query (`?token=`, percent-decoded), the
// cookie `radar_token`, an `Authorization: Bearer` header. Empty when none carries one.
std::string request_token(std::string_view target, std::string_view cookie_header, std::string_view authorization);

// Every byte but [A-Za-z0-9._~-] as %XX: a token fit for a cookie or a query.
std::string percent_encoded(std::string_view s);

// The path of a request target, its query dropped.
std::string_view target_path(std::string_view target);

}  // namespace radar::daq
