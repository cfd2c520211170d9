#pragma once
// An OpenIGTLink client built only on Debian's libopenigtlink (igtl::ClientSocket,
// igtl::MessageHeader, Unpack(1) with its CRC check), the way 3D Slicer or a PLUS client reads
// a server - none of robus's own reading code - so the live server is checked against the
// library's idea of the protocol. Used by tests/test_record_igtl_live.cpp and by the
// igtl-test-client helper of the CLI tests.
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/Core>
#include <openigtlink/igtlClientSocket.h>
#include <openigtlink/igtlImageMessage.h>
#include <openigtlink/igtlMessageHeader.h>
#include <openigtlink/igtlTransformMessage.h>

namespace robus::test {

struct IgtlReceivedTransform {
  std::string name;
  double timestamp = 0.0;
  Eigen::Matrix4d matrix = Eigen::Matrix4d::Identity();  // as sent (translation in mm)
};

struct IgtlReceivedImage {
  std::string name;
  double timestamp = 0.0;
  int size[3] = {0, 0, 0};
  float spacing[3] = {0, 0, 0};
  int scalar_type = 0, components = 0;
  Eigen::Matrix4d matrix = Eigen::Matrix4d::Identity();  // the IMAGE's own (origin = image centre, mm)
  std::vector<std::uint8_t> pixels;                      // kept when asked for
};

struct IgtlReceived {
  bool connected = false;
  int bad_crc = 0;                  // messages whose Unpack(1) failed
  std::map<std::string, int> other; // messages of other types, by type
  std::vector<IgtlReceivedTransform> transforms;
  std::vector<IgtlReceivedImage> images;
};

namespace igtl_client_detail {

// Reads n bytes; -1 on timeout with nothing read past the deadline, 0 when closed, else n.
inline int receive_fully(igtl::ClientSocket* s, void* data, int n, std::chrono::steady_clock::time_point deadline) {
  auto* p = static_cast<std::uint8_t*>(data);
  int got = 0;
  while (got < n) {
    const int k = s->Receive(p + got, n - got);
    if (k == 0) return 0;
    if (k < 0) {
      if (std::chrono::steady_clock::now() > deadline) return -1;
      continue;
    }
    got += k;
  }
  return n;
}

inline double timestamp_of(igtl::MessageBase* m) {
  unsigned int sec = 0, frac = 0;
  m->GetTimeStamp(&sec, &frac);
  return sec + frac / 4294967296.0;
}

inline Eigen::Matrix4d from_igtl(igtl::Matrix4x4& m) {
  Eigen::Matrix4d e;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) e(r, c) = m[r][c];
  return e;
}

}  // namespace igtl_client_detail

// Connects to host:port (retrying until connect_timeout_s), then reads messages until the
// server closes the connection, `done(received)` says so, or nothing arrives for idle_timeout_s.
inline IgtlReceived igtl_receive(const std::string& host, int port, double connect_timeout_s, double idle_timeout_s,
                                 bool keep_pixels, const std::function<bool(const IgtlReceived&)>& done = {}) {
  using clock = std::chrono::steady_clock;
  namespace d = igtl_client_detail;
  IgtlReceived out;
  igtl::ClientSocket::Pointer socket = igtl::ClientSocket::New();
  const auto connect_until = clock::now() + std::chrono::duration_cast<clock::duration>(
                                                std::chrono::duration<double>(connect_timeout_s));
  // libOpenIGTLink's connect resolves the host with gethostbyname, which is not thread-safe
  // (ThreadSanitizer caught two test clients connecting at once): one connect at a time.
  static std::mutex connect_mutex;
  auto connect = [&] {
    const std::lock_guard<std::mutex> lock(connect_mutex);
    return socket->ConnectToServer(host.c_str(), port);
  };
  while (connect() != 0) {
    if (clock::now() > connect_until) return out;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  out.connected = true;
  socket->SetReceiveTimeout(100);
  const auto idle = std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(idle_timeout_s));
  igtl::MessageHeader::Pointer header = igtl::MessageHeader::New();
  while (!(done && done(out))) {
    header->InitPack();
    if (d::receive_fully(socket, header->GetPackPointer(), header->GetPackSize(), clock::now() + idle) <= 0) break;
    header->Unpack();
    const std::string type = header->GetDeviceType();
    igtl::MessageBase::Pointer msg;
    igtl::TransformMessage::Pointer tm;
    igtl::ImageMessage::Pointer im;
    if (type == "TRANSFORM") msg = tm = igtl::TransformMessage::New();
    else if (type == "IMAGE") msg = im = igtl::ImageMessage::New();
    else msg = igtl::MessageBase::New();
    msg->SetMessageHeader(header);
    msg->AllocatePack();
    if (msg->GetPackBodySize() > 0 &&
        d::receive_fully(socket, msg->GetPackBodyPointer(), static_cast<int>(msg->GetPackBodySize()),
                         clock::now() + idle) <= 0)
      break;
    if (!tm && !im) {
      ++out.other[type];
      continue;
    }
    if (!(msg->Unpack(1) & igtl::MessageHeader::UNPACK_BODY)) {
      ++out.bad_crc;
      continue;
    }
    if (tm) {
      IgtlReceivedTransform t;
      t.name = tm->GetDeviceName();
      t.timestamp = d::timestamp_of(tm);
      igtl::Matrix4x4 m;
      tm->GetMatrix(m);
      t.matrix = d::from_igtl(m);
      out.transforms.push_back(t);
    } else {
      IgtlReceivedImage i;
      i.name = im->GetDeviceName();
      i.timestamp = d::timestamp_of(im);
      im->GetDimensions(i.size);
      im->GetSpacing(i.spacing);
      i.scalar_type = im->GetScalarType();
      i.components = im->GetNumComponents();
      igtl::Matrix4x4 m;
      im->GetMatrix(m);
      i.matrix = d::from_igtl(m);
      if (keep_pixels) {
        const auto* px = static_cast<const std::uint8_t*>(im->GetScalarPointer());
        i.pixels.assign(px, px + im->GetImageSize());
      }
      out.images.push_back(std::move(i));
    }
  }
  socket->CloseSocket();
  return out;
}

}  // namespace robus::test
