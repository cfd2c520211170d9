#pragma once
// Reading OpenIGTLink messages from a connected socket, shared by the recording client
// (igtl_client.h) and the live image source (igtl_image_source.h): the 58-byte header checked
// before anything in it is trusted, the body of a wanted TRANSFORM, TDATA or IMAGE message read
// and unpacked by libopenigtlink with its CRC-64 checked, every other body read past. The
// socket stays ours (poll with a stop flag, no library timeouts) so a stop is seen within
// 100 ms and a stalled peer never hangs the caller.
#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <openigtlink/igtlImageMessage.h>
#include <openigtlink/igtlMessageHeader.h>
#include <openigtlink/igtlTrackingDataMessage.h>
#include <openigtlink/igtlTransformMessage.h>

namespace robus::record {

// TCP connection to host:port with TCP_NODELAY; -1 when it cannot be made.
int igtl_connect(const std::string& host, int port);

// What reading one message gave.
enum class IgtlRead {
  kMessage,    // a wanted message, unpacked and its CRC checked: see the reader's accessors
  kSkipped,    // a valid header of a type or name not wanted (or not understood); body read past
  kBadBody,    // a wanted message whose CRC or body did not check: that message only is lost
  kBadHeader,  // an impossible header (version, size): nothing after it can be trusted; reconnect
  kClosed,     // the connection broke (or its header lied about the body size)
  kStopped,    // the stop flag was raised
};

// Header timestamp of a message (UNIX-epoch seconds); NaN when the sender left it zero.
double igtl_device_time(igtl::MessageBase* message);

// The pixels of an unpacked IMAGE message that is one whole 8-bit grey 2-D frame (scalar type
// uint8, one component, depth 1, no sub-volume, width and height positive) whose body really holds
// width x height bytes after its image header (the header's dimensions are the sender's word: a
// body too short for them is refused, never read past). nullptr for any other image.
const std::uint8_t* igtl_grey_frame_pixels(igtl::ImageMessage& image);

class IgtlStreamReader {
 public:
  // Whether the body of a message of this type and device name is wanted.
  using Want = std::function<bool(const std::string& type, const std::string& name)>;
  // clock: the caller's clock, read when a header has arrived (the message's arrival time).
  IgtlStreamReader(int fd, const std::atomic<bool>& stop, std::function<double()> clock);

  IgtlRead next(const Want& want);

  // The last header read (after anything but kClosed/kStopped before a header).
  const std::string& type() const { return type_; }
  const std::string& name() const { return name_; }
  std::uint16_t version() const { return version_; }
  std::uint64_t body_bytes() const { return body_; }
  double arrival_t() const { return arrival_t_; }
  // After kMessage: the unpacked message of its type (the others are null).
  igtl::TransformMessage* transform() const { return transform_.GetPointer(); }
  igtl::TrackingDataMessage* tracking_data() const { return tdata_.GetPointer(); }
  igtl::ImageMessage* image() const { return image_.GetPointer(); }
  igtl::MessageBase* message() const { return message_.GetPointer(); }

 private:
  bool skip_body();
  void drop_message();
  int fd_;
  const std::atomic<bool>& stop_;
  std::function<double()> clock_;
  igtl::MessageHeader::Pointer header_;
  igtl::MessageBase::Pointer message_;
  igtl::TransformMessage::Pointer transform_;
  igtl::TrackingDataMessage::Pointer tdata_;
  igtl::ImageMessage::Pointer image_;
  std::vector<std::uint8_t> scratch_;  // bodies read past, in chunks
  std::string type_, name_;
  std::uint16_t version_ = 0;
  std::uint64_t body_ = 0;
  double arrival_t_ = 0.0;
};

}  // namespace robus::record
