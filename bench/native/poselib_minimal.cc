// PoseLib's minimal solvers timed natively on the problems of examples/minimal_timing.rs (see run.sh).
// PoseLib is called through the symbols its Python wheel exports; only the layouts of the Eigen types in its
// signatures are declared here (Vector3d, and the 16-byte aligned Vector4d of CameraPose's quaternion).
#include <cstdio>
#include <cstdlib>
#include <chrono>
#include <string>
#include <vector>

namespace Eigen {
template <typename S, int R, int C, int O, int MR, int MC> struct Matrix;
template <> struct Matrix<double, 3, 1, 0, 3, 1> { double d[3]; };
template <> struct alignas(16) Matrix<double, 4, 1, 0, 4, 1> { double d[4]; };
} // namespace Eigen
using V3 = Eigen::Matrix<double, 3, 1, 0, 3, 1>;
using Points = std::vector<V3>;

namespace poselib {
struct CameraPose { Eigen::Matrix<double, 4, 1, 0, 4, 1> q; V3 t; };
using Poses = std::vector<CameraPose>;
int p3p(const Points &x, const Points &X, Poses *out);
int up2p(const Points &x, const Points &X, Poses *out);
int up2p(const Points &x, const Points &X, const V3 &g_cam, const V3 &g_world, Poses *out);
int ugp2p(const Points &p, const Points &x, const Points &X, Poses *out);
int ugp3ps(const Points &p, const Points &x, const Points &X, Poses *out, std::vector<double> *scales, bool filter);
} // namespace poselib

static double seconds() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// The problems of a file as vectors, `per` vectors each.
static std::vector<std::vector<V3>> read(const char *path, int per) {
    std::vector<std::vector<V3>> problems;
    FILE *f = std::fopen(path, "rb");
    if (!f) { std::perror(path); std::exit(1); }
    std::vector<double> v(3 * per);
    while (std::fread(v.data(), 8, v.size(), f) == v.size()) {
        problems.emplace_back(per);
        for (int k = 0; k < per; ++k) problems.back()[k] = {{v[3 * k], v[3 * k + 1], v[3 * k + 2]}};
    }
    std::fclose(f);
    return problems;
}

// Vectors first, first + 1, ... of a problem.
static Points take(const std::vector<V3> &p, int first, int count) { return Points(p.begin() + first, p.begin() + first + count); }

template <typename F> static void report(const char *name, int n, int rounds, F solve) {
    for (int r = 0; r < rounds; ++r) {
        double start = seconds();
        long found = 0;
        for (int i = 0; i < n; ++i) found += solve(i);
        double per_call = (seconds() - start) / n;
        std::printf("poselib %s %.1f ns %.4f solutions\n", name, per_call * 1e9, double(found) / n);
    }
}

int main(int argc, char **argv) {
    if (argc < 2) { std::fprintf(stderr, "usage: poselib_minimal DIR [ROUNDS]\n"); return 1; }
    std::string dir = argv[1];
    int rounds = argc > 2 ? std::atoi(argv[2]) : 5;
    poselib::Poses out;
    out.reserve(4);
    std::vector<double> scales;
    scales.reserve(4);

    auto triples = read((dir + "/p3p.bin").c_str(), 6);
    std::vector<Points> bearings, points;
    for (auto &t : triples) { bearings.push_back(take(t, 0, 3)); points.push_back(take(t, 3, 3)); }
    report("p3p", triples.size(), rounds, [&](int i) { return poselib::p3p(bearings[i], points[i], &out); });

    // Per problem: origins 0-2, bearings 3-5, central points 6-8, generalized 9-11, scaled generalized 12-14.
    auto upright = read((dir + "/upright.bin").c_str(), 15);
    int n = upright.size();
    std::vector<Points> o2(n), b2(n), c2(n), g2(n), o3(n), b3(n), s3(n);
    for (int i = 0; i < n; ++i) {
        auto &u = upright[i];
        o2[i] = take(u, 0, 2); b2[i] = take(u, 3, 2); c2[i] = take(u, 6, 2); g2[i] = take(u, 9, 2);
        o3[i] = take(u, 0, 3); b3[i] = take(u, 3, 3); s3[i] = take(u, 12, 3);
    }
    const V3 up = {{0.0, 1.0, 0.0}};
    report("up2p", n, rounds, [&](int i) { return poselib::up2p(b2[i], c2[i], &out); });
    report("up2p_gravity", n, rounds, [&](int i) { return poselib::up2p(b2[i], c2[i], up, up, &out); });
    report("ugp2p", n, rounds, [&](int i) { return poselib::ugp2p(o2[i], b2[i], g2[i], &out); });
    report("ugp3ps", n, rounds, [&](int i) { return poselib::ugp3ps(o3[i], b3[i], s3[i], &out, &scales, true); });
}
