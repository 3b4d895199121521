#include "manitrack/engine/model_file.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <unordered_map>
#include <algorithm>
#include <map>

#include "manitrack/engine/io.hpp"
#include "manitrack/engine/sensor_fit_estimator.hpp"
#include "manitrack/engine/registry.hpp"
#include "manitrack/sdk/error.hpp"
#include "manitrack/sdk/memory.hpp"
#include "manitrack/sdk/version.hpp"

namespace manitrack::engine {
namespace {

constexpr char kMagic[8] = {'M', 'T', 'M', 'O', 'D', 'E', 'L', '\x1a'};
constexpr std::size_t kHeaderSize = 32;

// FNV-1a 64 over little-endian 8-byte words in four interleaved lanes (word i feeds lane i % 4),
// the tail bytes into lane 0, the lanes folded into one FNV-1a: byte-wise FNV-1a is one
// dependent multiply per byte (~0.1 s for a 70 MB model); this is a multiply per 8 bytes
// per lane, and still finds every changed byte the byte-wise one finds.
std::uint64_t checksum(const char* data, std::size_t n) {
  constexpr std::uint64_t kBasis = 1469598103934665603ull, kPrime = 1099511628211ull;
  std::uint64_t lane[4] = {kBasis, kBasis ^ 1, kBasis ^ 2, kBasis ^ 3};
  const std::size_t words = n / 8;
  std::size_t i = 0;
  for (; i + 4 <= words; i += 4) {
    for (int k = 0; k < 4; ++k) {
      std::uint64_t w;
      std::memcpy(&w, data + 8 * (i + k), 8);
      lane[k] = (lane[k] ^ w) * kPrime;
    }
  }
  for (; i < words; ++i) {
    std::uint64_t w;
    std::memcpy(&w, data + 8 * i, 8);
    lane[i % 4] = (lane[i % 4] ^ w) * kPrime;
  }
  for (std::size_t b = 8 * words; b < n; ++b) lane[0] = (lane[0] ^ static_cast<unsigned char>(data[b])) * kPrime;
  std::uint64_t h = kBasis;
  for (std::uint64_t l : lane) h = (h ^ l) * kPrime;
  return (h ^ n) * kPrime;
}

// Matrices with at least this many rows and 2 columns share rows (see kMatrixRows below);
// smaller ones are written whole.
constexpr Eigen::Index kShareMinRows = 8;

// Entry type tags of an archive.
enum Tag : std::uint8_t { kInt = 0, kReal = 1, kString = 2, kMatrix = 3, kMatrixRows = 4 };

// ---- shared rows
//
// A trained compound model holds the same training rows several times: each activity's pose
// readout keeps every 2nd row of its pose regressor's targets, the pooled readout all the
// readouts' rows again, five components the same latent coordinates. A matrix of at least
// kShareMinRows rows and 2 columns is therefore written as segments (type tag kMatrixRows):
// each segment copies `count` rows from an earlier matrix of the same archive, or from the
// matrix's own block of new rows, with a constant step on both sides. Rows are compared bit
// for bit, so the reloaded matrix holds exactly the numbers written.
struct Segment {
  std::uint32_t source = 0;  // ordinal of an earlier shared matrix of the archive, or kNewRows
  std::int64_t dst_first = 0, dst_step = 1, src_first = 0, src_step = 1, count = 0;
};
constexpr std::uint32_t kNewRows = 0xffffffffu;  // the segment reads the matrix's own new rows

struct RowRef {
  std::uint32_t matrix;
  std::int64_t row;
};

std::uint64_t hash_row(const Eigen::MatrixXd& m, Eigen::Index r) {
  std::uint64_t h = 1469598103934665603ull ^ static_cast<std::uint64_t>(m.cols());
  for (Eigen::Index c = 0; c < m.cols(); ++c) {
    std::uint64_t w;
    std::memcpy(&w, &m.coeffRef(r, c), 8);
    h = (h ^ w) * 1099511628211ull;
    h ^= h >> 29;
  }
  return h;
}

bool same_row(const Eigen::MatrixXd& a, Eigen::Index ra, const Eigen::MatrixXd& b, Eigen::Index rb) {
  if (a.cols() != b.cols()) return false;
  for (Eigen::Index c = 0; c < a.cols(); ++c)
    if (std::memcmp(&a.coeffRef(ra, c), &b.coeffRef(rb, c), 8) != 0) return false;
  return true;
}

// Runs of (destination row, source row) pairs, both increasing by a constant step.
void append_runs(std::uint32_t source, const std::vector<std::pair<std::int64_t, std::int64_t>>& pairs,
                 std::vector<Segment>& out) {
  std::size_t k = 0;
  while (k < pairs.size()) {
    Segment s;
    s.source = source;
    s.dst_first = pairs[k].first;
    s.src_first = pairs[k].second;
    s.count = 1;
    if (k + 1 < pairs.size()) {
      s.dst_step = pairs[k + 1].first - pairs[k].first;
      s.src_step = pairs[k + 1].second - pairs[k].second;
      while (k + s.count < pairs.size() &&
             pairs[k + s.count].first - pairs[k + s.count - 1].first == s.dst_step &&
             pairs[k + s.count].second - pairs[k + s.count - 1].second == s.src_step)
        ++s.count;
    }
    out.push_back(s);
    k += static_cast<std::size_t>(s.count);
  }
}

// ---- writing
struct Writer {
  std::string out;
  // The shared matrices of the archive being written, by ordinal, and where each distinct row
  // first appeared (reset per archive: a segment only reads its own archive's matrices).
  std::vector<const Eigen::MatrixXd*> shared;
  std::unordered_map<std::uint64_t, std::vector<RowRef>> first_rows;

  template <class T>
  void pod(T v) {
    char buf[sizeof(T)];
    std::memcpy(buf, &v, sizeof(T));
    out.append(buf, sizeof(T));
  }
  void str(const std::string& s) {
    pod<std::uint64_t>(s.size());
    out += s;
  }
  void strings(const std::vector<std::string>& v) {
    pod<std::uint64_t>(v.size());
    for (const auto& s : v) str(s);
  }
  void doubles(const double* p, std::size_t n) { out.append(reinterpret_cast<const char*>(p), sizeof(double) * n); }
  void matrix(const Eigen::MatrixXd& m) {
    if (m.rows() < kShareMinRows || m.cols() < 2) {
      pod<std::uint8_t>(kMatrix);
      pod<std::int64_t>(m.rows());
      pod<std::int64_t>(m.cols());
      doubles(m.data(), static_cast<std::size_t>(m.size()));
      return;
    }
    const auto ordinal = static_cast<std::uint32_t>(shared.size());
    std::map<std::uint32_t, std::vector<std::pair<std::int64_t, std::int64_t>>> by_source;
    std::vector<std::pair<std::uint64_t, Eigen::Index>> fresh;  // (hash, row) of the new rows
    for (Eigen::Index r = 0; r < m.rows(); ++r) {
      const std::uint64_t h = hash_row(m, r);
      bool found = false;
      if (auto it = first_rows.find(h); it != first_rows.end()) {
        for (const RowRef& ref : it->second) {
          if (same_row(*shared[ref.matrix], ref.row, m, r)) {
            by_source[ref.matrix].push_back({r, ref.row});
            found = true;
            break;
          }
        }
      }
      if (!found) {
        by_source[kNewRows].push_back({r, static_cast<std::int64_t>(fresh.size())});
        fresh.push_back({h, r});
      }
    }
    std::vector<Segment> segments;
    for (const auto& [source, pairs] : by_source) append_runs(source, pairs, segments);
    pod<std::uint8_t>(kMatrixRows);
    pod<std::int64_t>(m.rows());
    pod<std::int64_t>(m.cols());
    pod<std::uint64_t>(fresh.size());
    pod<std::uint64_t>(segments.size());
    for (const Segment& s : segments) {
      pod<std::uint32_t>(s.source);
      pod<std::int64_t>(s.dst_first);
      pod<std::int64_t>(s.dst_step);
      pod<std::int64_t>(s.src_first);
      pod<std::int64_t>(s.src_step);
      pod<std::int64_t>(s.count);
    }
    // The new rows, column-major (fresh.size() x cols).
    for (Eigen::Index c = 0; c < m.cols(); ++c) {
      if (static_cast<Eigen::Index>(fresh.size()) == m.rows()) {
        doubles(&m.coeffRef(0, c), fresh.size());
        continue;
      }
      for (const auto& f : fresh) pod<double>(m(f.second, c));
    }
    shared.push_back(&m);
    for (const auto& [h, r] : fresh) first_rows[h].push_back({ordinal, r});
  }
  void archive(const StateArchive& ar) {
    shared.clear();
    first_rows.clear();
    str(ar.plugin);
    pod<std::int64_t>(ar.state_version);
    pod<std::uint64_t>(ar.entries().size());
    for (const auto& [key, value] : ar.entries()) {
      str(key);
      switch (value.index()) {
        case 0: pod<std::uint8_t>(kInt); pod<std::int64_t>(std::get<0>(value)); break;
        case 1: pod<std::uint8_t>(kReal); pod<double>(std::get<1>(value)); break;
        case 2: pod<std::uint8_t>(kString); str(std::get<2>(value)); break;
        case 3: matrix(std::get<3>(value)); break;
      }
    }
  }
};

// ---- reading, every read bounds-checked
//
// An archive is read in two passes over its entries: the first checks every entry and sizes
// its matrix (allocating, not writing), the second copies the numbers in. Why: in a fresh
// process every page written is a first-touch page fault; sizing all matrices first lets them
// be advised for huge pages together before any is written (advise_huge_pages; the matrices lie
// one after the other on the heap, see keep_large_blocks_on_the_heap, so a 2 MiB page can span
// several of them).
struct Reader {
  const char* data;
  std::size_t size;
  std::size_t pos;
  const std::string& name;
  std::vector<const Eigen::MatrixXd*> shared;  // as Writer::shared, for the archive being read

  // A sized matrix of the archive being read and where its numbers are in the file.
  struct Fill {
    Eigen::MatrixXd* m = nullptr;
    const char* values = nullptr;  // column-major: the whole matrix, or (shared rows) its new rows
    std::uint64_t n_new = 0;       // shared rows: rows at `values`
    bool shared_rows = false;
    std::vector<Segment> segments;
  };
  std::vector<Fill> fills;

  [[noreturn]] void fail(const std::string& what) const {
    throw Error("model file '" + name + "' is corrupt at byte " + std::to_string(pos) + ": " + what);
  }
  void need(std::size_t n, const char* what) const {
    if (n > size - pos) fail(std::string("expected ") + std::to_string(n) + " more bytes for " + what);
  }
  template <class T>
  T pod(const char* what) {
    need(sizeof(T), what);
    T v;
    std::memcpy(&v, data + pos, sizeof(T));
    pos += sizeof(T);
    return v;
  }
  std::string str(const char* what) {
    const auto n = pod<std::uint64_t>(what);
    need(n, what);
    std::string s(data + pos, n);
    pos += n;
    return s;
  }
  std::vector<std::string> strings(const char* what) {
    const auto n = pod<std::uint64_t>(what);
    if (n > size) fail(std::string("implausible count for ") + what);
    std::vector<std::string> v;
    for (std::uint64_t i = 0; i < n; ++i) v.push_back(str(what));
    return v;
  }
  // Each dimension is bounded by the file size even for an empty matrix (0 x 2^60 holds
  // no bytes, but every loop over its columns would run forever: found by fuzz_model).
  void check_size(std::int64_t rows, std::int64_t cols, const std::string& key) const {
    if (rows < 0 || cols < 0 || static_cast<std::uint64_t>(rows) > size || static_cast<std::uint64_t>(cols) > size ||
        (rows > 0 && static_cast<std::uint64_t>(cols) > size / 8 / rows)) {
      fail("implausible matrix size " + std::to_string(rows) + " x " + std::to_string(cols) + " for '" + key + "'");
    }
  }
  // A checksum proves the bytes are the ones written, not that they are numbers: a NaN
  // in a stored matrix would reach every output. Nothing this engine saves is NaN.
  void require_finite(const char* values, std::size_t n, std::int64_t rows, const std::string& key,
                      const char* what) const {
    for (std::size_t i = 0; i < n; ++i) {
      double v;
      std::memcpy(&v, values + 8 * i, 8);
      if (!std::isfinite(v)) {
        fail("matrix '" + key + "' in " + what + " holds a non-finite value (NaN or infinite) at row " +
             std::to_string(static_cast<std::int64_t>(i) % rows) + ", column " +
             std::to_string(static_cast<std::int64_t>(i) / rows));
      }
    }
  }
  void read_matrix(Eigen::MatrixXd& m, const std::string& key, const char* what) {
    const auto rows = pod<std::int64_t>(what);
    const auto cols = pod<std::int64_t>(what);
    check_size(rows, cols, key);
    const std::size_t n_bytes = sizeof(double) * static_cast<std::size_t>(rows * cols);
    need(n_bytes, what);
    require_finite(data + pos, static_cast<std::size_t>(rows * cols), rows, key, what);
    m.resize(rows, cols);
    Fill f;
    f.m = &m;
    f.values = data + pos;
    fills.push_back(std::move(f));
    pos += n_bytes;
  }
  void read_shared_matrix(Eigen::MatrixXd& m, const std::string& key, const char* what) {
    const auto rows = pod<std::int64_t>(what);
    const auto cols = pod<std::int64_t>(what);
    check_size(rows, cols, key);
    const auto n_new = pod<std::uint64_t>(what);
    const auto n_segments = pod<std::uint64_t>(what);
    if (rows < kShareMinRows || cols < 2 || n_new > static_cast<std::uint64_t>(rows) ||
        n_segments > static_cast<std::uint64_t>(rows))
      fail("implausible shared matrix '" + key + "' (" + std::to_string(rows) + " x " + std::to_string(cols) + ", " +
           std::to_string(n_new) + " new rows, " + std::to_string(n_segments) + " segments)");
    std::vector<Segment> segments(n_segments);
    for (Segment& s : segments) {
      s.source = pod<std::uint32_t>(what);
      s.dst_first = pod<std::int64_t>(what);
      s.dst_step = pod<std::int64_t>(what);
      s.src_first = pod<std::int64_t>(what);
      s.src_step = pod<std::int64_t>(what);
      s.count = pod<std::int64_t>(what);
    }
    const std::size_t n_values = static_cast<std::size_t>(n_new) * static_cast<std::size_t>(cols);
    need(sizeof(double) * n_values, what);
    const char* fresh = data + pos;
    require_finite(fresh, n_values, static_cast<std::int64_t>(std::max<std::uint64_t>(n_new, 1)), key, what);
    // Every row is written by exactly one segment, from a row that exists.
    std::vector<char> covered(static_cast<std::size_t>(rows), 0);
    for (const Segment& s : segments) {
      const Eigen::Index src_rows =
          s.source == kNewRows ? static_cast<Eigen::Index>(n_new)
                               : (s.source < shared.size() && shared[s.source]->cols() == cols ? shared[s.source]->rows() : -1);
      if (src_rows < 0) fail("segment of '" + key + "' reads matrix " + std::to_string(s.source) + ", which is not an earlier " +
                             std::to_string(cols) + "-column matrix of " + what);
      // The count first: count - 1 of a corrupt count (INT64_MIN) would overflow.
      if (s.count < 1 || s.count > rows) fail("segment of '" + key + "' in " + what + " reaches outside its matrices");
      const std::int64_t last = s.count - 1;
      auto inside = [](std::int64_t first, std::int64_t step, std::int64_t last_k, std::int64_t n) {
        return first >= 0 && first < n && step >= -n && step <= n && first + step * last_k >= 0 && first + step * last_k < n;
      };
      if (!inside(s.dst_first, s.dst_step, last, rows) || !inside(s.src_first, s.src_step, last, src_rows))
        fail("segment of '" + key + "' in " + what + " reaches outside its matrices");
      for (std::int64_t k = 0; k < s.count; ++k) {
        char& c = covered[static_cast<std::size_t>(s.dst_first + s.dst_step * k)];
        if (c) fail("row " + std::to_string(s.dst_first + s.dst_step * k) + " of '" + key + "' is written twice");
        c = 1;
      }
    }
    if (std::find(covered.begin(), covered.end(), 0) != covered.end()) fail("'" + key + "' has rows no segment writes");
    m.resize(rows, cols);
    Fill f;
    f.m = &m;
    f.values = fresh;
    f.n_new = n_new;
    f.shared_rows = true;
    f.segments = std::move(segments);
    fills.push_back(std::move(f));
    pos += sizeof(double) * n_values;
    shared.push_back(&m);
  }
  // The second pass: every matrix of the archive is sized and checked; copy the numbers in,
  // in file order (a segment reads only earlier matrices, which are filled by then).
  void fill_matrices() {
    std::vector<FreshBuffer> buffers;
    buffers.reserve(fills.size());
    for (const Fill& f : fills) buffers.push_back(fresh_buffer(*f.m));
    advise_huge_pages(buffers.data(), buffers.size());
    for (const Fill& f : fills) {
      Eigen::MatrixXd& m = *f.m;
      if (!f.shared_rows) {
        if (m.size() > 0) std::memcpy(m.data(), f.values, sizeof(double) * static_cast<std::size_t>(m.size()));
        continue;  // an empty matrix has no data()
      }
      const Eigen::Index rows = m.rows();
      for (const Segment& s : f.segments) {
        for (Eigen::Index c = 0; c < m.cols(); ++c) {
          double* dst = m.data() + c * rows;
          if (s.source == kNewRows) {
            const char* src = f.values + 8 * static_cast<std::size_t>(c * static_cast<Eigen::Index>(f.n_new));
            if (s.dst_step == 1 && s.src_step == 1) {
              std::memcpy(dst + s.dst_first, src + 8 * s.src_first, 8 * static_cast<std::size_t>(s.count));
              continue;
            }
            for (std::int64_t k = 0; k < s.count; ++k)
              std::memcpy(dst + s.dst_first + s.dst_step * k, src + 8 * (s.src_first + s.src_step * k), 8);
          } else {
            const Eigen::MatrixXd& from = *shared[s.source];
            const double* src = from.data() + c * from.rows();
            for (std::int64_t k = 0; k < s.count; ++k) dst[s.dst_first + s.dst_step * k] = src[s.src_first + s.src_step * k];
          }
        }
      }
    }
    fills.clear();
  }
  StateArchive archive(const char* what) {
    shared.clear();
    fills.clear();
    StateArchive ar;
    ar.plugin = str(what);
    ar.state_version = static_cast<int>(pod<std::int64_t>(what));
    const auto n = pod<std::uint64_t>(what);
    if (n > size) fail(std::string("implausible entry count in ") + what);
    for (std::uint64_t i = 0; i < n; ++i) {
      std::string key = str(what);
      if (ar.has(key)) fail("entry '" + key + "' appears twice in " + what);
      const auto tag = pod<std::uint8_t>(what);
      switch (tag) {
        case kInt: ar.entries()[key] = pod<std::int64_t>(what); break;
        case kReal: {
          const double v = pod<double>(what);
          if (!std::isfinite(v)) fail("number '" + key + "' in " + what + " is not finite (NaN or infinite)");
          ar.entries()[key] = v;
          break;
        }
        case kString: ar.entries()[key] = str(what); break;
        case kMatrix:
        case kMatrixRows: {
          // Sized in place and filled after the last entry: fills and later segments reach the
          // matrix through its address (std::map nodes do not move).
          StateArchive::Value& slot = ar.entries()[key];
          slot = Eigen::MatrixXd();
          auto& m = std::get<Eigen::MatrixXd>(slot);
          if (tag == kMatrix) read_matrix(m, key, what);
          else read_shared_matrix(m, key, what);
          break;
        }
        default:
          fail("unknown entry type " + std::to_string(tag) + " for '" + key + "' in " + what);
      }
    }
    fill_matrices();
    return ar;
  }
};

// The bytes of a model file: mapped read-only where it is a regular file (no heap copy of the
// file, so none of its pages is a first-touch fault of the process: MAP_POPULATE maps the
// page cache in one call), otherwise read with io::read_file, which also gives the messages
// for a missing, unreadable or non-regular file. Model files are replaced by renaming
// (io::write_file_atomically), so the mapped file keeps its contents while it is read.
class FileBytes {
 public:
  explicit FileBytes(const std::string& path) {
    // stat before open: opening a named pipe only to close it again would leave its writer
    // without a reader for a moment (SIGPIPE), so only a regular file is opened here.
    struct stat st {};
    const int fd = ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode) ? ::open(path.c_str(), O_RDONLY | O_CLOEXEC) : -1;
    if (fd >= 0 && ::fstat(fd, &st) == 0 && S_ISREG(st.st_mode) && st.st_size > 0) {
      void* p = ::mmap(nullptr, static_cast<std::size_t>(st.st_size), PROT_READ, MAP_PRIVATE | MAP_POPULATE, fd, 0);
      if (p != MAP_FAILED) {
        map_ = p;
        size_ = static_cast<std::size_t>(st.st_size);
      }
    }
    if (fd >= 0) ::close(fd);
    if (!map_) {
      copy_ = io::read_file(path, "model file");
      size_ = copy_.size();
    }
  }
  ~FileBytes() {
    if (map_) ::munmap(map_, size_);
  }
  FileBytes(const FileBytes&) = delete;
  FileBytes& operator=(const FileBytes&) = delete;
  const char* data() const { return map_ ? static_cast<const char*>(map_) : copy_.data(); }
  std::size_t size() const { return size_; }

 private:
  void* map_ = nullptr;
  std::size_t size_ = 0;
  std::string copy_;
};

// Lets glibc's malloc serve the blocks of a model load from its heap instead of one mmap each.
// Why: glibc mmaps every block above its threshold (128 KiB in a fresh process) and unmaps it
// on free, so (1) the archive's ~270 matrices lie in separate mappings, each with its header
// page already written, which keeps most 2 MiB regions from becoming huge pages, and (2) the
// memory of the archive's matrices, freed as each plugin has copied its state, is returned to
// the kernel, and the next plugin's copy faults in fresh pages again. From the heap, the
// matrices of an archive are one contiguous run (advised for huge pages at once) and the
// plugins' copies reuse the freed matrices' pages: 1.2 k instead of 12 k page faults for the
// default model (docs/results.md section 12). The means is glibc's own dynamic threshold
// (mallopt(3), M_MMAP_THRESHOLD): freeing an mmapped block of at most 32 MiB raises the
// threshold to that block's size (and the trim threshold to twice it); a load would raise it
// anyway at its first free of a large matrix, moments later, only to a smaller size. Once per
// process; elsewhere than glibc, nothing.
void keep_large_blocks_on_the_heap() {
#if defined(__GLIBC__)
  static const bool done = [] {
    // Just below glibc's DEFAULT_MMAP_THRESHOLD_MAX (32 MiB with 8-byte longs), with room for
    // the block header; volatile so that the pair is not optimised away.
    const std::size_t bytes = 4u * 1024u * 1024u * sizeof(long) - (std::size_t(64) << 10);
    void* volatile block = std::malloc(bytes);
    std::free(block);
    return true;
  }();
  (void)done;
#endif
}

ModelFile parse(const char* data, std::size_t size, const std::string& name);

}  // namespace

std::uint64_t model_checksum(const char* data, std::size_t size) { return checksum(data, size); }

std::vector<std::string> SensorSetup::sensor_names() const {
  std::vector<std::string> names;
  for (const auto& s : sensors) names.push_back(s.name);
  return names;
}

std::string serialize_model(const ModelFile& model) {
  Writer p;
  p.str(MANITRACK_SDK_VERSION_STRING);
  p.str(model.method);
  p.str(model.config_text);
  p.strings(model.activities);
  p.pod<std::uint32_t>(model.sensors.observation == data::Observation::Gravity ? 1 : 0);
  p.pod<std::uint64_t>(model.sensors.sensors.size());
  for (const auto& s : model.sensors.sensors) {
    p.str(s.name);
    p.str(s.segment);
    p.str(s.toward);
    p.str(s.side);
  }
  p.strings(model.sensors.columns);
  p.pod<std::uint8_t>(model.body ? 1 : 0);
  if (model.body) {
    StateArchive body;
    model.body->save(body);
    p.archive(body);
  }
  p.archive(model.estimator);

  Writer h;
  h.out.append(kMagic, sizeof kMagic);
  h.pod<std::uint32_t>(kModelFormatVersion);
  h.pod<std::uint32_t>(MANITRACK_SDK_ABI_VERSION);
  h.pod<std::uint64_t>(p.out.size());
  h.pod<std::uint64_t>(checksum(p.out.data(), p.out.size()));
  return h.out + p.out;
}

namespace {

ModelFile parse(const char* data, std::size_t size, const std::string& name) {
  if (size < kHeaderSize) {
    if (size >= sizeof kMagic && std::memcmp(data, kMagic, sizeof kMagic) != 0) {
      throw Error("'" + name + "' is not a manitrack model file (wrong magic bytes)");
    }
    throw Error("model file '" + name + "' is truncated: " + std::to_string(size) +
                " bytes, shorter than the 32-byte header");
  }
  if (std::memcmp(data, kMagic, sizeof kMagic) != 0) {
    throw Error("'" + name + "' is not a manitrack model file (wrong magic bytes; expected a file written by "
                "manitrack-train)");
  }
  Reader r{data, size, sizeof kMagic, name, {}, {}};
  ModelFile model;
  model.format_version = r.pod<std::uint32_t>("format version");
  if (model.format_version != kModelFormatVersion) {
    throw Error("model file '" + name + "' has format version " + std::to_string(model.format_version) +
                ", this build reads version " + std::to_string(kModelFormatVersion) + "; retrain the model");
  }
  model.sdk_abi = r.pod<std::uint32_t>("SDK ABI version");
  // ABI 3 changed only ParameterSpec (declared ranges), which no model file holds: a model
  // written by an ABI 2 build reads the same.
  if (model.sdk_abi != MANITRACK_SDK_ABI_VERSION && !(model.sdk_abi == 2 && MANITRACK_SDK_ABI_VERSION == 3)) {
    throw Error("model file '" + name + "' was written with plugin SDK ABI " + std::to_string(model.sdk_abi) +
                ", this build uses ABI " + std::to_string(MANITRACK_SDK_ABI_VERSION) +
                "; plugin states may differ: retrain the model");
  }
  const auto payload = r.pod<std::uint64_t>("payload size");
  const auto stored_checksum = r.pod<std::uint64_t>("checksum");
  if (size - kHeaderSize != payload) {
    throw Error("model file '" + name + "' is " +
                std::string(size - kHeaderSize < payload ? "truncated" : "followed by extra bytes") +
                ": the header announces " + std::to_string(payload) + " bytes of payload, the file has " +
                std::to_string(size - kHeaderSize));
  }
  if (checksum(data + kHeaderSize, payload) != stored_checksum) {
    throw Error("model file '" + name + "' is corrupt: its checksum does not match its contents");
  }
  model.sdk_version = r.str("SDK version");
  model.method = r.str("method name");
  model.config_text = r.str("config text");
  model.activities = r.strings("activity names");
  const auto obs = r.pod<std::uint32_t>("observation kind");
  if (obs > 1) r.fail("unknown observation kind " + std::to_string(obs));
  model.sensors.observation = obs == 1 ? data::Observation::Gravity : data::Observation::PitchRoll;
  const auto n_sensors = r.pod<std::uint64_t>("sensor count");
  if (n_sensors > 10000) r.fail("implausible sensor count");
  for (std::uint64_t i = 0; i < n_sensors; ++i) {
    data::SensorSpec s;
    s.name = r.str("sensor name");
    s.segment = r.str("sensor segment");
    s.toward = r.str("sensor bone end");
    s.side = r.str("sensor side");
    if (s.side != "left" && s.side != "right") r.fail("sensor side '" + s.side + "' is neither left nor right");
    model.sensors.sensors.push_back(std::move(s));
  }
  model.sensors.columns = r.strings("sensor columns");
  if (r.pod<std::uint8_t>("body flag") != 0) {
    StateArchive body = r.archive("body model");
    model.body = std::make_shared<const data::BodyModel>(data::BodyModel::load(body));
  }
  model.estimator = r.archive("estimator state");
  if (r.pos != size) r.fail("unexpected bytes after the estimator state");
  return model;
}

}  // namespace

ModelFile parse_model(const std::string& bytes, const std::string& name) {
  return parse(bytes.data(), bytes.size(), name);
}

void write_model_file(const std::string& path, const ModelFile& model) {
  io::write_file_atomically(path, serialize_model(model));
}

ModelFile read_model_file(const std::string& path) {
  keep_large_blocks_on_the_heap();
  const FileBytes bytes(path);
  return parse(bytes.data(), bytes.size(), path);
}

namespace {

// [sensor_fit] of the config the model was trained with (model files before it have none: off).
std::unique_ptr<Estimator> fitted(std::unique_ptr<Estimator> estimator, const ModelFile& model) {
  if (model.config_text.empty()) return estimator;
  const Config config = Config::from_string(model.config_text, model.method + " model's config");
  return with_sensor_fit(std::move(estimator), SensorFitOptions::from(config), model.body, model.sensors.sensors,
                         model.sensors.observation);
}

}  // namespace

std::unique_ptr<Estimator> load_estimator(const ModelFile& model, const PluginRegistry& registry) {
  const MethodEntry& entry = find_method(model.method);
  try {
    return fitted(entry.load(model.estimator, registry), model);
  } catch (const Error& e) {
    throw Error("cannot load the '" + model.method + "' model: " + e.what());
  }
}

std::unique_ptr<Estimator> take_estimator(ModelFile& model, const PluginRegistry& registry) {
  const MethodEntry& entry = find_method(model.method);
  StateArchive state = std::move(model.estimator);
  model.estimator = StateArchive();
  try {
    return fitted(entry.load_owned ? entry.load_owned(std::move(state), registry) : entry.load(state, registry),
                  model);
  } catch (const Error& e) {
    throw Error("cannot load the '" + model.method + "' model: " + e.what());
  }
}

}  // namespace manitrack::engine
