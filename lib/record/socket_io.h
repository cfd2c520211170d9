#pragma once
// Writing a whole buffer to a stream socket: the OpenIGTLink servers of robus (the live view,
// the loopback peers) send each packed message with it.
#include <cstddef>

namespace robus::record {

// False on an error or a closed peer (or an SO_SNDTIMEO that ran out with the message part-sent);
// never raises SIGPIPE.
bool send_all(int fd, const void* data, std::size_t n);

}  // namespace robus::record
