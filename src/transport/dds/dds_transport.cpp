// csc-teleop — the DDS core: hand-off rings, the sender thread, control dispatch.
#include "transport/dds/dds_transport.hpp"

#include <pthread.h>
#include <semaphore.h>

#include <algorithm>
#include <cerrno>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <utility>

#include "transport/dds/dds_limits.hpp"
#include "transport/text_checks.hpp"

namespace csc::transport::dds {

// ---------------------------------------------------------------------------------------------
// The sender thread: one per transport (participant), draining every publisher's ring.

class SenderThread {
 public:
  SenderThread() {
    if (sem_init(&wake_, 0, 0) != 0) throw std::runtime_error("dds: sem_init failed");
  }
  ~SenderThread() {
    if (thread_.joinable()) {
      stop_.store(true, std::memory_order_release);
      sem_post(&wake_);
      thread_.join();
    }
    sem_destroy(&wake_);
  }
  SenderThread(const SenderThread&) = delete;
  SenderThread& operator=(const SenderThread&) = delete;

  void add(Drainable* p) {
    std::lock_guard<std::mutex> lock(mu_);
    publishers_.push_back(p);
    if (!thread_.joinable()) {
      thread_ = std::thread([this] { run(); });
      if (priority_ > 0) apply_priority(priority_);
      if (cpu_ >= 0) apply_cpu(cpu_);
    }
  }
  /// Returns once no drain of `p` is in progress (the drain holds the same mutex).
  void remove(Drainable* p) noexcept {
    std::lock_guard<std::mutex> lock(mu_);
    publishers_.erase(std::remove(publishers_.begin(), publishers_.end(), p), publishers_.end());
  }
  /// Real-time side: wakes the sender if it sleeps. Lock-free; at most one sem_post per sleep.
  void notify() noexcept {
    if (sleeping_.exchange(false, std::memory_order_acq_rel)) sem_post(&wake_);
  }
  bool set_priority(int fifo_priority) {
    std::lock_guard<std::mutex> lock(mu_);
    priority_ = fifo_priority;
    return !thread_.joinable() || apply_priority(fifo_priority);
  }
  bool set_cpu(int cpu) {
    std::lock_guard<std::mutex> lock(mu_);
    cpu_ = cpu;
    return !thread_.joinable() || apply_cpu(cpu);
  }

 private:
  bool apply_cpu(int cpu) noexcept {
    cpu_set_t set;
    CPU_ZERO(&set);
    if (cpu >= 0) {
      CPU_SET(static_cast<unsigned>(cpu), &set);
    } else {
      for (unsigned c = 0; c < std::thread::hardware_concurrency(); ++c) CPU_SET(c, &set);
    }
    return pthread_setaffinity_np(thread_.native_handle(), sizeof set, &set) == 0;
  }
  bool apply_priority(int priority) noexcept {
    sched_param sp{};
    sp.sched_priority = priority;
    return pthread_setschedparam(thread_.native_handle(), priority > 0 ? SCHED_FIFO : SCHED_OTHER, &sp) == 0;
  }
  bool drain_all() noexcept {
    std::lock_guard<std::mutex> lock(mu_);
    bool any = false;
    for (auto* p : publishers_) any = p->drain() || any;
    return any;
  }
  bool any_queued() noexcept {
    std::lock_guard<std::mutex> lock(mu_);
    return std::any_of(publishers_.begin(), publishers_.end(), [](const Drainable* p) { return p->queued(); });
  }
  void run() noexcept {
    pthread_setname_np(pthread_self(), "csc-dds-tx");
    while (!stop_.load(std::memory_order_acquire)) {
      drain_all();
      // Event count: announce the sleep, then look once more; a publish after the announcement
      // takes the flag and posts, so either this look or the post sees its sample.
      sleeping_.store(true, std::memory_order_seq_cst);
      if (any_queued() && sleeping_.exchange(false, std::memory_order_acq_rel)) continue;
      while (sem_wait(&wake_) != 0 && errno == EINTR) {
      }
    }
    drain_all();
  }

  std::mutex mu_;  // the publisher list and drains; never taken by the loop
  std::vector<Drainable*> publishers_;
  int priority_ = 0;
  int cpu_ = -1;
  std::thread thread_;
  sem_t wake_{};
  std::atomic<bool> sleeping_{false};
  std::atomic<bool> stop_{false};
};

namespace {

void check_node_name(const std::string& n) {
  if (n.size() > kNodeNameMax)
    throw std::invalid_argument("dds: node name '" + n + "' is longer than " + std::to_string(kNodeNameMax) +
                                " characters");
}

void check_spec(const TopicSpec& spec) {
  if (spec.topic.empty()) throw std::invalid_argument("dds: empty topic name");
  check_node_name(spec.node);
  check_node_name(spec.instance);
}

}  // namespace

std::string bounded_text(const std::string& s, std::size_t max_bytes) {
  if (s.size() <= max_bytes) return s;
  std::size_t n = max_bytes;
  while (n > 0 && (static_cast<unsigned char>(s[n]) & 0xC0) == 0x80) --n;  // not inside a character
  return s.substr(0, n);
}

// ---------------------------------------------------------------------------------------------
// Publisher.

DdsPublisher::DdsPublisher(std::shared_ptr<Participant> participant, std::shared_ptr<SenderThread> sender,
                           const TopicSpec& spec)
    : spec_(spec), participant_(std::move(participant)), sender_(std::move(sender)), ring_(spec.queue_capacity) {
  check_spec(spec_);
  if (spec_.node.empty()) throw std::invalid_argument("dds: a publisher of '" + spec_.topic + "' names no writer node");
  writer_ = participant_->create_writer(stream_topic(spec_.topic, spec_.node), spec_.kind, spec_.node);
  sender_->add(this);
}

DdsPublisher::~DdsPublisher() { sender_->remove(this); }

bool DdsPublisher::publish(const Sample& s) noexcept {
  if (!fits_wire(spec_.kind, s)) {
    rejected_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  if (!ring_.push(s)) {
    dropped_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  sender_->notify();
  return true;
}

bool DdsPublisher::drain() noexcept {
  Sample s;
  bool any = false;
  while (ring_.pop(s)) {
    (writer_->write(s) ? written_ : write_errors_).fetch_add(1, std::memory_order_relaxed);
    any = true;
  }
  return any;
}

// ---------------------------------------------------------------------------------------------
// Subscriber.

DdsSubscriber::DdsSubscriber(std::shared_ptr<Participant> participant, const TopicSpec& spec)
    : spec_(spec), ring_(spec.queue_capacity), participant_(std::move(participant)) {
  check_spec(spec_);
  if (spec_.instance.empty())
    throw std::invalid_argument("dds: a subscriber of '" + spec_.topic +
                                "' names no writer node (TopicSpec::instance): each writer has its own topic");
  reader_ = participant_->create_reader(stream_topic(spec_.topic, spec_.instance), spec_.kind, spec_.instance, *this);
}

DdsSubscriber::~DdsSubscriber() { reader_.reset(); }

void DdsSubscriber::deliver(const Sample& s) noexcept {
  received_.fetch_add(1, std::memory_order_relaxed);
  if (!ring_.push(s)) dropped_.fetch_add(1, std::memory_order_relaxed);
}

// ---------------------------------------------------------------------------------------------
// Control: a queue and a dispatch thread per channel.

/// A thread running queued jobs in order: where handlers are called, never on a middleware
/// thread. Bounded: a handler that blocks loses the excess (counted).
class DispatchThread {
 public:
  static constexpr std::size_t kMaxQueued = 4096;

  explicit DispatchThread(const char* name) : name_(name), thread_([this] { run(); }) {}
  ~DispatchThread() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      stop_ = true;
    }
    cv_.notify_one();
    thread_.join();
  }
  DispatchThread(const DispatchThread&) = delete;
  DispatchThread& operator=(const DispatchThread&) = delete;

  void push(std::function<void()> job) noexcept {
    try {
      std::lock_guard<std::mutex> lock(mu_);
      if (queue_.size() >= kMaxQueued) {
        ++dropped_;
        return;
      }
      queue_.push_back(std::move(job));
    } catch (...) {  // allocation failed: the job is lost, counted
      std::lock_guard<std::mutex> lock(mu_);
      ++dropped_;
      return;
    }
    cv_.notify_one();
  }
  std::uint64_t dropped() const {
    std::lock_guard<std::mutex> lock(mu_);
    return dropped_;
  }

 private:
  void run() noexcept {
    pthread_setname_np(pthread_self(), name_);
    std::unique_lock<std::mutex> lock(mu_);
    while (true) {
      cv_.wait(lock, [this] { return stop_ || !queue_.empty(); });
      if (stop_) return;
      std::function<void()> job = std::move(queue_.front());
      queue_.pop_front();
      lock.unlock();
      try {
        job();
      } catch (...) {
        // A throwing handler must not end the dispatch thread.
      }
      lock.lock();
    }
  }

  const char* name_;
  mutable std::mutex mu_;  // queue_, stop_, dropped_
  std::condition_variable cv_;
  std::deque<std::function<void()>> queue_;
  bool stop_ = false;
  std::uint64_t dropped_ = 0;
  std::thread thread_;  // last: starts once every member is ready
};

DdsControlChannel::DdsControlChannel(std::shared_ptr<Participant> participant, const std::string& node)
    : node_(node), participant_(std::move(participant)), dispatch_(std::make_unique<DispatchThread>("csc-dds-ctl")) {
  check_node_name(node_);
  endpoints_ = participant_->create_control(*this);
}

DdsControlChannel::~DdsControlChannel() {
  endpoints_.reset();  // no delivery after this
  dispatch_.reset();   // waits for a handler in progress
}

void DdsControlChannel::publish_status(const NodeStatus& s) {
  NodeStatus w = s;
  w.node = bounded_text(s.node.empty() ? node_ : s.node, kNodeNameMax);
  w.role = bounded_text(s.role, kRoleMax);
  w.message = bounded_text(s.message, kTextMax);
  if (w.position.size() > kMaxPosition) w.position.resize(kMaxPosition);
  endpoints_->write(w);
}

void DdsControlChannel::send_command(const TrialCommand& c) {
  TrialCommand w = c;
  w.from = bounded_text(c.from.empty() ? node_ : c.from, kNodeNameMax);
  w.reason = bounded_text(c.reason, kTextMax);
  endpoints_->write(w);
}

void DdsControlChannel::on_status(std::function<void(const NodeStatus&, std::int64_t)> h) {
  auto p = h ? std::make_shared<const StatusHandler>(std::move(h)) : nullptr;
  std::lock_guard<std::mutex> lock(handlers_mu_);
  status_handler_ = std::move(p);
}
void DdsControlChannel::on_command(std::function<void(const TrialCommand&, std::int64_t)> h) {
  auto p = h ? std::make_shared<const CommandHandler>(std::move(h)) : nullptr;
  std::lock_guard<std::mutex> lock(handlers_mu_);
  command_handler_ = std::move(p);
}
std::uint64_t DdsControlChannel::dispatch_dropped() const noexcept { return dispatch_->dropped(); }

// Peer text is bounded and made printable before any handler (a log, a file, a terminal) sees
// it, whichever vendor took it (text_checks.hpp).
void DdsControlChannel::deliver(NodeStatus&& s, std::int64_t arrival_ns) noexcept {
  try {
    sanitize(s);
  } catch (...) {  // no memory for the checked text: the item is lost, like a full queue
    return;
  }
  // The handler current when the item is dispatched (set from any thread meanwhile).
  dispatch_->push([this, s = std::move(s), arrival_ns] {
    std::shared_ptr<const StatusHandler> h;
    {
      std::lock_guard<std::mutex> lock(handlers_mu_);
      h = status_handler_;
    }
    if (h) (*h)(s, arrival_ns);
  });
}
void DdsControlChannel::deliver(TrialCommand&& c, std::int64_t arrival_ns) noexcept {
  try {
    sanitize(c);
  } catch (...) {
    return;
  }
  dispatch_->push([this, c = std::move(c), arrival_ns] {
    std::shared_ptr<const CommandHandler> h;
    {
      std::lock_guard<std::mutex> lock(handlers_mu_);
      h = command_handler_;
    }
    if (h) (*h)(c, arrival_ns);
  });
}

// ---------------------------------------------------------------------------------------------
// Monitoring stream.

DdsMonitorPublisher::DdsMonitorPublisher(std::shared_ptr<Participant> participant, std::shared_ptr<SenderThread> sender,
                                         const std::string& node, std::uint64_t fingerprint)
    : participant_(std::move(participant)), sender_(std::move(sender)), ring_(8) {
  check_node_name(node);
  writer_ = participant_->create_monitor_writer(node, fingerprint);
  sender_->add(this);
}

DdsMonitorPublisher::~DdsMonitorPublisher() { sender_->remove(this); }

bool DdsMonitorPublisher::publish(const MonitorRow& row) noexcept {
  if (row.n > kMaxMonitorValues || !ring_.push(row)) {
    dropped_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  sender_->notify();
  return true;
}

bool DdsMonitorPublisher::drain() noexcept {
  MonitorRow row;
  bool any = false;
  while (ring_.pop(row)) {
    if (writer_->write(row)) written_.fetch_add(1, std::memory_order_relaxed);
    any = true;
  }
  return any;
}

DdsMonitorSubscription::DdsMonitorSubscription(std::shared_ptr<Participant> participant,
                                               std::function<void(const MonitorUpdate&, std::int64_t)> handler)
    : participant_(std::move(participant)),
      handler_(std::move(handler)),
      dispatch_(std::make_unique<DispatchThread>("csc-dds-mon")) {
  reader_ = participant_->create_monitor_reader(*this);
}

DdsMonitorSubscription::~DdsMonitorSubscription() {
  reader_.reset();    // no delivery after this
  dispatch_.reset();  // waits for a handler in progress
}

void DdsMonitorSubscription::deliver(MonitorUpdate&& u, std::int64_t arrival_ns) noexcept {
  try {
    u.node = sanitize_text(u.node, kNodeNameMax);
  } catch (...) {
    return;
  }
  dispatch_->push([this, u = std::move(u), arrival_ns] { handler_(u, arrival_ns); });
}

// ---------------------------------------------------------------------------------------------
// Transport.

DdsTransport::DdsTransport(std::shared_ptr<Participant> participant)
    : participant_(std::move(participant)), sender_(std::make_shared<SenderThread>()) {}

DdsTransport::~DdsTransport() = default;

std::unique_ptr<DdsPublisher> DdsTransport::open_publisher(const TopicSpec& spec) {
  return std::make_unique<DdsPublisher>(participant_, sender_, spec);
}
std::unique_ptr<DdsSubscriber> DdsTransport::open_subscriber(const TopicSpec& spec) {
  return std::make_unique<DdsSubscriber>(participant_, spec);
}
std::unique_ptr<DdsControlChannel> DdsTransport::open_control_channel(const std::string& node) {
  return std::make_unique<DdsControlChannel>(participant_, node);
}

std::unique_ptr<MonitorPublisher> DdsTransport::make_monitor_publisher(const std::string& node, std::uint64_t fingerprint) {
  return std::make_unique<DdsMonitorPublisher>(participant_, sender_, node, fingerprint);
}

std::unique_ptr<MonitorSubscription> DdsTransport::subscribe_monitor(
    std::function<void(const MonitorUpdate&, std::int64_t)> handler) {
  return std::make_unique<DdsMonitorSubscription>(participant_, std::move(handler));
}

bool DdsTransport::set_sender_priority(int fifo_priority) {
  if (fifo_priority < 0 || fifo_priority > 99)
    throw std::invalid_argument("dds: sender priority " + std::to_string(fifo_priority) + " is outside 0..99");
  return sender_->set_priority(fifo_priority);
}

bool DdsTransport::set_sender_cpu(int cpu) {
  if (cpu < -1 || cpu >= static_cast<int>(std::thread::hardware_concurrency()))
    throw std::invalid_argument("dds: CPU " + std::to_string(cpu) + " does not exist (0.." +
                                std::to_string(std::thread::hardware_concurrency() - 1) + ", or -1: any)");
  return sender_->set_cpu(cpu);
}

}  // namespace csc::transport::dds
