// A TCP proxy that breaks the link on command, for the fault tests: the
// kernel here has no netem, so cuts, blackholes and delay happen here.
//   fault_proxy --to HOST:PORT --port-file FILE --control FIFO
// Commands, one per line on the control FIFO:
//   cut        close every connection and refuse new ones (a cable pulled, a reset)
//   blackhole  keep connections open but pass nothing either way (TCP does not notice)
//   delay MS   pass everything, MS later in each direction
//   restore    pass everything at once again
#include <atomic>
#include <deque>
#include <fstream>
#include <iostream>
#include <memory>
#include <thread>

#include <CLI/CLI.hpp>
#include <asio.hpp>

namespace {

enum class Mode { kPass, kCut, kBlackhole };

struct State {
  Mode mode = Mode::kPass;
  std::chrono::milliseconds delay{0};
};

// One direction of one connection: reads, holds each chunk DELAY, writes in order.
class Pipe : public std::enable_shared_from_this<Pipe> {
 public:
  Pipe(asio::ip::tcp::socket& from, asio::ip::tcp::socket& to, const State& state,
       std::function<void()> on_end)
      : from_(from),
        to_(to),
        state_(state),
        timer_(from.get_executor()),
        on_end_(std::move(on_end)) {}
  void Start() { Read(); }

 private:
  struct Chunk {
    std::string bytes;
    std::chrono::steady_clock::time_point due;
  };
  void Read() {
    from_.async_read_some(
        asio::buffer(buf_), [self = shared_from_this()](std::error_code ec, size_t n) {
          if (ec) return self->on_end_();
          // Blackholed bytes are gone, as on a dead route.
          if (self->state_.mode == Mode::kPass) {
            self->queue_.push_back({std::string(self->buf_.data(), n),
                                    std::chrono::steady_clock::now() + self->state_.delay});
            if (self->queue_.size() == 1) self->WriteNext();
          }
          self->Read();
        });
  }
  void WriteNext() {
    if (queue_.empty()) return;
    timer_.expires_at(queue_.front().due);
    timer_.async_wait([self = shared_from_this()](std::error_code) {
      asio::async_write(self->to_, asio::buffer(self->queue_.front().bytes),
                        [self](std::error_code ec, size_t) {
                          if (ec) return self->on_end_();
                          self->queue_.pop_front();
                          self->WriteNext();
                        });
    });
  }
  asio::ip::tcp::socket& from_;
  asio::ip::tcp::socket& to_;
  const State& state_;
  asio::steady_timer timer_;
  std::function<void()> on_end_;
  std::array<char, 16384> buf_;
  std::deque<Chunk> queue_;
};

struct Connection {
  asio::ip::tcp::socket client, server;
  explicit Connection(asio::io_context& io) : client(io), server(io) {}
  void Close() {
    std::error_code ec;
    client.close(ec);
    server.close(ec);
  }
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"fault-injecting TCP proxy for the fault tests"};
  std::string to, port_file, control;
  app.add_option("--to", to, "HOST:PORT to forward to")->required();
  app.add_option("--port-file", port_file, "write the port listened on here")->required();
  app.add_option("--control", control, "FIFO of commands")->required();
  CLI11_PARSE(app, argc, argv);
  const size_t colon = to.rfind(':');
  asio::io_context io;
  asio::ip::tcp::resolver resolver(io);
  const auto target = *resolver.resolve(to.substr(0, colon), to.substr(colon + 1)).begin();
  asio::ip::tcp::acceptor acceptor(io, {asio::ip::make_address("127.0.0.1"), 0});
  std::ofstream(port_file) << acceptor.local_endpoint().port() << "\n";
  State state;
  std::vector<std::shared_ptr<Connection>> connections;

  std::function<void()> accept = [&] {
    auto c = std::make_shared<Connection>(io);
    acceptor.async_accept(c->client, [&, c](std::error_code ec) {
      if (ec) return;
      if (state.mode == Mode::kCut) {
        c->Close();
      } else {
        connections.push_back(c);
        c->server.async_connect(target, [&, c](std::error_code ec2) {
          if (ec2) return c->Close();
          auto end = [c] { c->Close(); };
          std::make_shared<Pipe>(c->client, c->server, state, end)->Start();
          std::make_shared<Pipe>(c->server, c->client, state, end)->Start();
        });
      }
      accept();
    });
  };
  accept();

  std::thread commands([&] {
    for (;;) {
      std::ifstream in(control);  // reopened after each writer closes the FIFO
      for (std::string line; std::getline(in, line);) {
        asio::post(io, [&, line] {
          std::cerr << "fault_proxy: " << line << std::endl;
          if (line == "cut") {
            state.mode = Mode::kCut;
            for (auto& c : connections) c->Close();
            connections.clear();
          } else if (line == "blackhole") {
            state.mode = Mode::kBlackhole;
          } else if (line.rfind("delay ", 0) == 0) {
            state.mode = Mode::kPass;
            state.delay = std::chrono::milliseconds(std::stoi(line.substr(6)));
          } else if (line == "restore") {
            state = State{};
          } else if (line == "quit") {
            io.stop();
          }
        });
        if (line == "quit") return;
      }
    }
  });
  io.run();
  commands.join();
  return 0;
}
