// Cross-check of the data side against the reference of docs/results.md section 1: the
// nearest-neighbour baseline (closest training sensor vector -> its pose and activity) on
// bandai-10/take-6, clean and noisy, pitch/roll (or --gravity). If sensors, metrics or the
// split differed from the reference implementation's, these figures would not land near
// its 3.1 deg / 16.5 mm / 80 % (clean) and 5.3 deg / 26.3 mm / 64 % (noisy).
// Run: build/bench/data_check [--gravity]
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <nanoflann.hpp>
#include "manitrack/data/dataset.hpp"
#include "manitrack/data/metrics.hpp"
using namespace manitrack::data;
int main(int argc, char** argv) {
  for (int noisy = 0; noisy < 2; ++noisy) {
    FoldOptions o; o.noise.enabled = noisy;
    if (argc > 1 && std::strcmp(argv[1], "--gravity") == 0) o.observation = Observation::Gravity;
    Fold f = load_fold("bandai-10/take-6", o);
    long n = 0; for (auto& r : f.train) n += r.poses.rows();
    const int ds = f.train[0].sensors.cols();
    Eigen::MatrixXd S(n, ds), Y(n, f.train[0].poses.cols()); std::vector<int> A(n);
    long k = 0;
    for (auto& r : f.train) { int a = std::find(f.activities.begin(), f.activities.end(), r.activity) - f.activities.begin();
      S.middleRows(k, r.poses.rows()) = r.sensors; Y.middleRows(k, r.poses.rows()) = r.poses; for (int i=0;i<r.poses.rows();++i) A[k+i]=a; k += r.poses.rows(); }
    using KD = nanoflann::KDTreeEigenMatrixAdaptor<Eigen::MatrixXd, -1, nanoflann::metric_L2>;
    KD kd(ds, std::cref(S), 10);
    double ea=0, ed=0; long cnt=0, correct=0;
    for (auto& t : f.test) {
      const Eigen::Index m = t.frames.poses.rows();
      Eigen::MatrixXd Ye(m, Y.cols());
      for (Eigen::Index i=0;i<m;++i) {
        std::vector<double> q(ds); for (int c=0;c<ds;++c) q[c]=t.frames.sensors(i,c);
        size_t idx; double d2; nanoflann::KNNResultSet<double> rs(1); rs.init(&idx,&d2);
        kd.index->findNeighbors(rs, q.data(), nanoflann::SearchParams());
        Ye.row(i) = Y.row(idx); correct += A[idx]==t.activity[i];
      }
      const BodyModel& b = *t.frames.body;
      ea += angular_error_deg(b, Ye, t.frames.poses).sum();
      ed += position_error_mm_from_pose(b, Ye, t.frames.joint_positions).sum();
      cnt += m;
    }
    printf("%s nearest neighbour: e_ang %.2f deg, e_dist %.1f mm, class %.1f%% (all frames, %ld)\n", noisy?"noisy":"clean", ea/cnt, ed/cnt, 100.0*correct/cnt, cnt);
  }
}
