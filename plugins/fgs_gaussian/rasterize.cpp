// CPU rasterizer for 3D Gaussian splatting: projection with the EWA Jacobian, depth sort,
// 8x16 tile binning, front-to-back alpha compositing of C value channels plus depth and
// accumulated opacity, and a hand-written backward pass for every input.
//
// Conventions: the camera is a pinhole with intrinsics (fx, fy, cx, cy) in pixels, OpenCV
// frame (x right, y down, z forward); pixel (i, j) has its centre at continuous coordinates
// (i, j). viewmat is the 4x4 world-to-camera transform. Quaternions are (w, x, y, z) and must
// be unit length (normalised by the caller); scales are standard deviations in metres.
//
// One View object holds every buffer of one camera between its forward and backward calls and
// is reused across iterations, so steady-state training does not allocate.

#include <torch/extension.h>
#include <ATen/Parallel.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#if defined(__SSE__) || defined(__x86_64__)
#include <pmmintrin.h>
#include <xmmintrin.h>
#define FGS_HAVE_SSE 1
#endif
#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace {

constexpr int TW = 8;   // tile width: one AVX vector of pixels per row
constexpr int TH = 16;  // tile height
constexpr int TP = TW * TH;
constexpr float ALPHA_MIN = 1.0f / 255.0f;
constexpr float ALPHA_MAX = 0.99f;
constexpr float T_MIN = 1e-4f;
constexpr float DILATE = 0.3f;
// Added to the ellipse's level k = 2 ln(o / ALPHA_MIN) when cutting it into tiles and rows:
// a pixel outside the grown ellipse has alpha below ALPHA_MIN * exp(-LEVEL_MARGIN / 2), far
// below the threshold whatever the rounding, so the tiles and rows left out hold no pixel the
// compositing would keep.
constexpr float LEVEL_MARGIN = 0.1f;

// Denormals flushed to zero (FTZ | DAZ) on a worker of the intra-op thread pool, for the
// chunk it runs and after: the pool's threads run tensor work only.
inline void flush_denormals_on_worker() {
#ifdef FGS_HAVE_SSE
  _mm_setcsr(_mm_getcsr() | 0x8040);
#endif
}

// Denormals flushed to zero on the calling thread while in scope, and its own mode restored
// when the scope ends (also the caller runs chunks of a parallel loop): a mode left behind
// changes every later floating-point result of the caller's thread (scipy's KD-tree build
// recursed until the stack overflowed on a thread a render had left flushing denormals).
class FlushDenormals {
 public:
  FlushDenormals() {
#ifdef FGS_HAVE_SSE
    saved_ = _mm_getcsr();
    _mm_setcsr(saved_ | 0x8040);
#endif
  }
  ~FlushDenormals() {
#ifdef FGS_HAVE_SSE
    _mm_setcsr(saved_);
#endif
  }
  FlushDenormals(const FlushDenormals&) = delete;
  FlushDenormals& operator=(const FlushDenormals&) = delete;

 private:
  unsigned int saved_ = 0;
};

inline void quat_to_rot(const float* q, float* R) {
  const float w = q[0], x = q[1], y = q[2], z = q[3];
  R[0] = 1.f - 2.f * (y * y + z * z);
  R[1] = 2.f * (x * y - w * z);
  R[2] = 2.f * (x * z + w * y);
  R[3] = 2.f * (x * y + w * z);
  R[4] = 1.f - 2.f * (x * x + z * z);
  R[5] = 2.f * (y * z - w * x);
  R[6] = 2.f * (x * z - w * y);
  R[7] = 2.f * (y * z + w * x);
  R[8] = 1.f - 2.f * (x * x + y * y);
}

// What tile binning reads of one visible Gaussian, in one cache line: its centre (u, v) and
// y half-extent ey (pixels), its bounding box of tiles rc (x0, x1, y0, y1; ends excluded),
// and its ellipse grown to level K: at offset dx from u (|dx| <= xr) its rows are
// dy = slope * dx +- sd * sqrt(K - dx^2 * iA); the top point is at dx = xt, the bottom at -xt.
struct alignas(64) BinRecord {
  float u, v, ey, K, xr, xt, slope, sd, iA;
  int32_t rc[4];
};

// Whether row r of a tile has a pixel still compositing (alive flags, TP of them).
inline bool row_alive(const float* alive, int r) {
  float a = 0.f;
  for (int c = 0; c < TW; ++c) a += alive[r * TW + c];
  return a > 0.f;
}

// Per-Gaussian gradient slots accumulated by the compositing backward.
enum { G_U = 0, G_V, G_A, G_B, G_C, G_O, G_Z, G_NFIXED };

class View {
 public:
  View() = default;

  // Returns (values (H,W,C), depth (H,W), alpha (H,W)); the tensors are owned by the view and
  // overwritten by its next forward call.
  std::vector<torch::Tensor> forward(torch::Tensor means, torch::Tensor quats, torch::Tensor scales,
                                     torch::Tensor opacities, torch::Tensor values, torch::Tensor viewmat,
                                     double fx, double fy, double cx, double cy, int64_t width, int64_t height,
                                     double near_plane) {
    TORCH_CHECK(means.dim() == 2 && means.size(1) == 3, "means must be (N,3)");
    N_ = means.size(0);
    TORCH_CHECK(quats.size(0) == N_ && quats.size(1) == 4, "quats must be (N,4)");
    TORCH_CHECK(scales.size(0) == N_ && scales.size(1) == 3, "scales must be (N,3)");
    TORCH_CHECK(opacities.numel() == N_, "opacities must be (N,)");
    TORCH_CHECK(values.dim() == 2 && values.size(0) == N_, "values must be (N,C)");
    TORCH_CHECK(width > 0 && height > 0, "image size must be positive");
    means_ = means.contiguous().to(torch::kFloat32);
    quats_ = quats.contiguous().to(torch::kFloat32);
    scales_ = scales.contiguous().to(torch::kFloat32);
    opac_ = opacities.contiguous().to(torch::kFloat32).reshape({N_});
    values_ = values.contiguous().to(torch::kFloat32);
    C_ = values.size(1);
    auto vm = viewmat.to(torch::kFloat64).contiguous();
    const double* vmp = vm.data_ptr<double>();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) Rv_[r * 3 + c] = (float)vmp[r * 4 + c];
      tv_[r] = (float)vmp[r * 4 + 3];
    }
    fx_ = (float)fx; fy_ = (float)fy; cx_ = (float)cx; cy_ = (float)cy;
    W_ = (int)width; H_ = (int)height; near_ = (float)near_plane;
    tx_ = (W_ + TW - 1) / TW;
    ty_ = (H_ + TH - 1) / TH;
    ntiles_ = tx_ * ty_;
    FlushDenormals ftz;

    resize_buffers();
    project();
    sort_and_bin();
    composite();
    return {out_vals_, out_depth_, out_alpha_};
  }

  // Gradients of a loss with respect to the inputs of the last forward call, given the
  // gradients of its three outputs. Returns (d means, d quats, d scales, d opacities,
  // d values, d means2d (N,2) in pixels); the last is for densification statistics.
  std::vector<torch::Tensor> backward(torch::Tensor g_vals, torch::Tensor g_depth, torch::Tensor g_alpha) {
    TORCH_CHECK(N_ >= 0 && out_vals_.defined(), "backward() called before forward()");
    auto gv = g_vals.contiguous().to(torch::kFloat32);
    auto gd = g_depth.contiguous().to(torch::kFloat32);
    auto ga = g_alpha.contiguous().to(torch::kFloat32);
    TORCH_CHECK(gv.numel() == (int64_t)H_ * W_ * C_, "grad of values has the wrong size");
    TORCH_CHECK(gd.numel() == (int64_t)H_ * W_ && ga.numel() == (int64_t)H_ * W_, "grad of depth/alpha has the wrong size");
    FlushDenormals ftz;
    const int nthreads = std::max(1, at::get_num_threads());
    const int64_t stride = G_NFIXED + C_;
    if ((int)tgrad_.size() < nthreads) tgrad_.resize(nthreads);
    if ((int)tdirty_.size() < nthreads) tdirty_.resize(nthreads);
    for (int t = 0; t < nthreads; ++t) {
      tgrad_[t].resize((size_t)N_ * stride);
      tdirty_[t] = false;
    }
    composite_backward(gv.data_ptr<float>(), gd.data_ptr<float>(), ga.data_ptr<float>(), nthreads);
    ensure(g_means_, {N_, 3});
    ensure(g_quats_, {N_, 4});
    ensure(g_scales_, {N_, 3});
    ensure(g_opac_, {N_});
    ensure(g_values_, {N_, C_});
    ensure(g_mean2d_, {N_, 2});
    project_backward(nthreads);
    return {g_means_, g_quats_, g_scales_, g_opac_, g_values_, g_mean2d_};
  }

  // Diagnostics of the last forward call: (number of visible Gaussians, tile-list entries).
  std::vector<int64_t> stats() const { return {(int64_t)nvis_, (int64_t)tile_list_.size()}; }

  // Per-Gaussian screen radius (pixels, 0 = not visible) of the last forward call.
  torch::Tensor radii() const {
    auto r = torch::zeros({N_}, torch::kInt32);
    auto* rp = r.data_ptr<int32_t>();
    for (int64_t i = 0; i < N_; ++i) rp[i] = vis_[i] ? radius_[i] : 0;
    return r;
  }

 private:
  static void ensure(torch::Tensor& t, std::vector<int64_t> shape) {
    if (!t.defined() || t.sizes() != c10::IntArrayRef(shape)) t = torch::empty(shape, torch::kFloat32);
  }

  void resize_buffers() {
    proj_.resize((size_t)N_ * 8);  // u, v, conic a, b, c, z, opacity, unused (the binning reads bins_)
    bins_.resize(N_);
    radius_.resize(N_);
    vis_.resize(N_);
    ensure(out_vals_, {H_, W_, C_});
    ensure(out_depth_, {H_, W_});
    ensure(out_alpha_, {H_, W_});
    tfinal_.resize((size_t)H_ * W_);
    last_.resize((size_t)H_ * W_);
    tile_start_.resize(ntiles_ + 1);
    tile_last_.resize(ntiles_);
    const int nthreads = std::max(1, at::get_num_threads());
    if ((int)tdirty_.size() < nthreads) tdirty_.resize(nthreads);
  }

  // 2D covariance (a, b, c) of Gaussian i, plus the pieces the backward needs.
  void project() {
    const float* m = means_.data_ptr<float>();
    const float* q = quats_.data_ptr<float>();
    const float* s = scales_.data_ptr<float>();
    const float* o = opac_.data_ptr<float>();
    const float limx_lo = -(cx_ + 0.15f * W_) / fx_, limx_hi = (W_ - cx_ + 0.15f * W_) / fx_;
    const float limy_lo = -(cy_ + 0.15f * H_) / fy_, limy_hi = (H_ - cy_ + 0.15f * H_) / fy_;
    at::parallel_for(0, N_, 1024, [&](int64_t b, int64_t e) {
      flush_denormals_on_worker();
      for (int64_t i = b; i < e; ++i) {
        vis_[i] = 0;
        const float* p = m + 3 * i;
        const float xc = Rv_[0] * p[0] + Rv_[1] * p[1] + Rv_[2] * p[2] + tv_[0];
        const float yc = Rv_[3] * p[0] + Rv_[4] * p[1] + Rv_[5] * p[2] + tv_[1];
        const float zc = Rv_[6] * p[0] + Rv_[7] * p[1] + Rv_[8] * p[2] + tv_[2];
        if (!(zc > near_)) continue;
        const float iz = 1.f / zc;
        float txz = std::min(limx_hi, std::max(limx_lo, xc * iz));
        float tyz = std::min(limy_hi, std::max(limy_lo, yc * iz));
        // J (2x3) = [[fx/z, 0, -fx tx/z], [0, fy/z, -fy ty/z]] with tx = x/z clamped
        const float J00 = fx_ * iz, J02 = -fx_ * txz * iz, J11 = fy_ * iz, J12 = -fy_ * tyz * iz;
        float Rq[9];
        quat_to_rot(q + 4 * i, Rq);
        float M[9];
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) M[r * 3 + c] = Rq[r * 3 + c] * s[3 * i + c];
        float S[9];
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) S[r * 3 + c] = M[r * 3] * M[c * 3] + M[r * 3 + 1] * M[c * 3 + 1] + M[r * 3 + 2] * M[c * 3 + 2];
        // T = J W (2x3)
        float T0[3], T1[3];
        for (int c = 0; c < 3; ++c) {
          T0[c] = J00 * Rv_[c] + J02 * Rv_[6 + c];
          T1[c] = J11 * Rv_[3 + c] + J12 * Rv_[6 + c];
        }
        float ST0[3], ST1[3];
        for (int r = 0; r < 3; ++r) {
          ST0[r] = S[r * 3] * T0[0] + S[r * 3 + 1] * T0[1] + S[r * 3 + 2] * T0[2];
          ST1[r] = S[r * 3] * T1[0] + S[r * 3 + 1] * T1[1] + S[r * 3 + 2] * T1[2];
        }
        const float A = T0[0] * ST0[0] + T0[1] * ST0[1] + T0[2] * ST0[2] + DILATE;
        const float B = T0[0] * ST1[0] + T0[1] * ST1[1] + T0[2] * ST1[2];
        const float Cc = T1[0] * ST1[0] + T1[1] * ST1[1] + T1[2] * ST1[2] + DILATE;
        const float det = A * Cc - B * B;
        if (!(det > 0.f)) continue;
        const float idet = 1.f / det;
        // Pixels where o * exp(-d^T Q d / 2) >= ALPHA_MIN lie in the ellipse d^T Q d <= k,
        // whose half-extents along x and y are sqrt(k * Sigma2_xx) and sqrt(k * Sigma2_yy).
        if (!(o[i] >= ALPHA_MIN)) continue;
        const float k = 2.f * std::log(o[i] / ALPHA_MIN);
        const float ex = std::sqrt(k * A) + 1.f, ey = std::sqrt(k * Cc) + 1.f;
        const int rad = (int)std::ceil(std::max(ex, ey));
        const float u = fx_ * xc * iz + cx_, v = fy_ * yc * iz + cy_;
        const int x0 = std::max(0, (int)std::floor((u - ex) / TW));
        const int x1 = std::min(tx_, (int)std::floor((u + ex) / TW) + 1);
        const int y0 = std::max(0, (int)std::floor((v - ey) / TH));
        const int y1 = std::min(ty_, (int)std::floor((v + ey) / TH) + 1);
        if (x1 <= x0 || y1 <= y0) continue;
        float* P = proj_.data() + 8 * i;
        P[0] = u; P[1] = v;
        P[2] = Cc * idet; P[3] = -B * idet; P[4] = A * idet;
        P[5] = zc; P[6] = o[i];
        // For cutting the ellipse into tile columns (sort_and_bin), with a level a little above
        // k so that every pixel the compositing would keep stays inside (BinRecord).
        const float K = k + LEVEL_MARGIN;
        BinRecord& br = bins_[i];
        br.u = u; br.v = v; br.ey = ey;
        br.K = K; br.xr = std::sqrt(K * A); br.xt = B * std::sqrt(K / Cc);
        br.slope = B / A; br.sd = std::sqrt(det / A); br.iA = 1.f / A;
        br.rc[0] = x0; br.rc[1] = x1; br.rc[2] = y0; br.rc[3] = y1;
        radius_[i] = rad;
        vis_[i] = 1;
      }
    });
  }

  void sort_and_bin() {
    order_.clear();
    keys_.clear();
    for (int64_t i = 0; i < N_; ++i) {
      if (!vis_[i]) continue;
      float z = proj_[8 * i + 5];
      uint32_t k;
      std::memcpy(&k, &z, 4);  // z > 0: the bit pattern sorts like the value
      keys_.push_back(k);
      order_.push_back((int32_t)i);
    }
    nvis_ = order_.size();
    // LSD radix sort, 3 passes of 11 bits
    tmp_keys_.resize(nvis_);
    tmp_order_.resize(nvis_);
    for (int pass = 0; pass < 3; ++pass) {
      const int shift = pass * 11;
      uint32_t hist[2048];
      std::memset(hist, 0, sizeof(hist));
      for (size_t j = 0; j < nvis_; ++j) hist[(keys_[j] >> shift) & 2047u]++;
      uint32_t sum = 0;
      for (int b = 0; b < 2048; ++b) {
        uint32_t h = hist[b];
        hist[b] = sum;
        sum += h;
      }
      for (size_t j = 0; j < nvis_; ++j) {
        uint32_t d = hist[(keys_[j] >> shift) & 2047u]++;
        tmp_keys_[d] = keys_[j];
        tmp_order_[d] = order_[j];
      }
      keys_.swap(tmp_keys_);
      order_.swap(tmp_order_);
    }
    // Tile binning in depth order: each Gaussian goes to the tiles its ellipse reaches (not
    // every tile of its bounding box), with the rows of the tile it reaches. In parallel over
    // contiguous runs of the depth order, one per part: a part counts its entries per tile,
    // then writes them after those of the parts before it, so every tile's list is in depth
    // order, the same list a single pass would make.
    const int nparts = (int)std::max<int64_t>(1, std::min<int64_t>(at::get_num_threads(), (int64_t)nvis_ / 256 + 1));
    part_counts_.assign((size_t)nparts * ntiles_, 0);
    auto part_range = [&](int64_t part, size_t* jb, size_t* je) {
      *jb = nvis_ * (size_t)part / nparts;
      *je = nvis_ * (size_t)(part + 1) / nparts;
    };
    if ((int)part_rows_.size() < nparts) part_rows_.resize(nparts);
    at::parallel_for(0, nparts, 1, [&](int64_t pb, int64_t pe) {
      for (int64_t part = pb; part < pe; ++part) {
        int32_t* cnt = part_counts_.data() + part * ntiles_;
        std::vector<int32_t>& rows = part_rows_[part];  // (r0, r1) of every column, in order
        rows.clear();
        size_t jb, je;
        part_range(part, &jb, &je);
        for (size_t j = jb; j < je; ++j) {
          if (j + 16 < je) __builtin_prefetch(&bins_[order_[j + 16]]);  // depth order: scattered records
          const BinRecord& br = bins_[order_[j]];
          for (int tx = br.rc[0]; tx < br.rc[1]; ++tx) {
            int r0, r1;
            if (!column_rows(br, tx, &r0, &r1)) r0 = 1, r1 = 0;
            rows.push_back(r0);
            rows.push_back(r1);
            for (int ty = r0 / TH; r0 <= r1 && ty <= r1 / TH; ++ty) cnt[ty * tx_ + tx]++;
          }
        }
      }
    });
    tile_start_[0] = 0;
    for (int t = 0; t < ntiles_; ++t) {
      int32_t pos = tile_start_[t];
      for (int part = 0; part < nparts; ++part) {  // counts -> where each part starts writing
        int32_t& c = part_counts_[(size_t)part * ntiles_ + t];
        const int32_t n = c;
        c = pos;
        pos += n;
      }
      tile_start_[t + 1] = pos;
    }
    tile_list_.resize(tile_start_[ntiles_]);
    tile_rows_.resize(tile_start_[ntiles_]);
    at::parallel_for(0, nparts, 1, [&](int64_t pb, int64_t pe) {
      for (int64_t part = pb; part < pe; ++part) {
        int32_t* fill = part_counts_.data() + part * ntiles_;
        const int32_t* rows = part_rows_[part].data();
        size_t jb, je;
        part_range(part, &jb, &je);
        for (size_t j = jb; j < je; ++j) {
          const int32_t g = order_[j];
          const int* rc = bins_[g].rc;
          for (int tx = rc[0]; tx < rc[1]; ++tx, rows += 2) {
            const int r0 = rows[0], r1 = rows[1];
            if (r0 > r1) continue;
            for (int ty = r0 / TH; ty <= r1 / TH; ++ty) {
              const int pos = fill[ty * tx_ + tx]++;
              tile_list_[pos] = g;
              const int lo = std::max(0, r0 - ty * TH), hi = std::min(TH - 1, r1 - ty * TH);
              tile_rows_[pos] = (uint16_t)(lo | (hi << 8));
            }
          }
        }
      }
    });
  }

  // The image rows [*r0, *r1] where Gaussian g may reach pixels of tile column tx (inside
  // its bounding box of tiles rc and the rows of its y half-extent); false when it reaches
  // none. Conservative: LEVEL_MARGIN keeps every pixel the compositing would keep.
  bool column_rows(const BinRecord& br, int tx, int* r0, int* r1) const {
    const float u = br.u, v = br.v, ey = br.ey, K = br.K, xr = br.xr, xt = br.xt, slope = br.slope, sd = br.sd, iA = br.iA;
    const int* rc = br.rc;
    const float dx0 = std::max((float)(tx * TW) - u, -xr);
    const float dx1 = std::min((float)(std::min(W_, tx * TW + TW) - 1) - u, xr);
    if (dx0 > dx1) return false;
    const float xa = std::min(dx1, std::max(dx0, xt)), xb = std::min(dx1, std::max(dx0, -xt));
    const float hi = slope * xa + sd * std::sqrt(std::max(0.f, K - xa * xa * iA));
    const float lo = slope * xb - sd * std::sqrt(std::max(0.f, K - xb * xb * iA));
    *r0 = std::max({(int)std::floor(v + lo) - 1, (int)std::floor(v - ey), rc[2] * TH});
    *r1 = std::min({(int)std::ceil(v + hi) + 1, (int)std::ceil(v + ey), rc[3] * TH - 1, H_ - 1});
    return *r0 <= *r1;
  }

  void composite() {
    float* ov = out_vals_.data_ptr<float>();
    float* od = out_depth_.data_ptr<float>();
    float* oa = out_alpha_.data_ptr<float>();
    const float* vals = values_.data_ptr<float>();
    const int C = (int)C_;
    // Tiles are handed out a few at a time to whichever thread is free (their costs differ
    // by orders of magnitude); each tile's pixels depend on that tile alone, so the image is
    // the same whatever the order.
    std::atomic<int64_t> next_tile{0};
    constexpr int64_t CHUNK = 4;
    at::parallel_for(0, std::max(1, at::get_num_threads()), 1, [&](int64_t, int64_t) {
      flush_denormals_on_worker();
      std::vector<float> acc((size_t)C * TP);
      alignas(64) float px[TP], py[TP], T[TP], D[TP], w[TP], alive[TP];
      alignas(64) int32_t last[TP];
      for (int64_t tb; (tb = next_tile.fetch_add(CHUNK)) < ntiles_;)  // the next CHUNK tiles, while any are left
      for (int64_t tile = tb, te = std::min<int64_t>(ntiles_, tb + CHUNK); tile < te; ++tile) {
        const int x0 = (int)(tile % tx_) * TW, y0 = (int)(tile / tx_) * TH;
        int nalive = 0;
        for (int p = 0; p < TP; ++p) {
          const int x = x0 + (p % TW), y = y0 + (p / TW);
          px[p] = (float)x;
          py[p] = (float)y;
          const bool in = x < W_ && y < H_;
          alive[p] = in ? 1.f : 0.f;
          nalive += in;
          T[p] = 1.f;
          D[p] = 0.f;
          last[p] = -1;
        }
        std::fill(acc.begin(), acc.end(), 0.f);
        const int32_t s0 = tile_start_[tile], s1 = tile_start_[tile + 1];
        int kmax = -1;
        int row_a = 0, row_z = TH;
        for (int32_t k = s0; k < s1; ++k) {
          const int32_t g = tile_list_[k];
          const float* P = proj_.data() + 8 * g;
          const float u = P[0], v = P[1], a = P[2], b = P[3], c = P[4], z = P[5], o = P[6];
          const int32_t kl = k - s0;
          // its rows in the tile, less those where every pixel has stopped (they would add 0)
          const int pb = TW * std::max(tile_rows_[k] & 255, row_a), pe = TW * std::min((tile_rows_[k] >> 8) + 1, row_z);
          if (pe <= pb) continue;
          int any = 0;
#pragma omp simd reduction(+ : any)
          for (int p = pb; p < pe; ++p) {
            const float dx = px[p] - u, dy = py[p] - v;
            const float power = -0.5f * (a * dx * dx + c * dy * dy) - b * dx * dy;
            float al = std::min(ALPHA_MAX, o * std::exp(power));
            const bool ok = (power <= 0.f) & (al >= ALPHA_MIN) & (alive[p] > 0.f);
            al = ok ? al : 0.f;
            const float tT = T[p] * (1.f - al);
            const bool stop = ok & (tT < T_MIN);
            al = stop ? 0.f : al;
            alive[p] = stop ? 0.f : alive[p];
            w[p] = al * T[p];
            T[p] = (al > 0.f) ? tT : T[p];
            last[p] = (al > 0.f) ? kl : last[p];
            any += (al > 0.f);
          }
          if (!any) continue;
          kmax = kl;
          for (int ch = 0; ch < C; ++ch) {
            const float val = vals[(int64_t)g * C + ch];
            float* A = acc.data() + ch * TP;
#pragma omp simd
            for (int p = pb; p < pe; ++p) A[p] += val * w[p];
          }
#pragma omp simd
          for (int p = pb; p < pe; ++p) D[p] += z * w[p];
          if (((kl & 7) == 7)) {  // the rows [row_a, row_z) that still have a pixel alive
            while (row_a < row_z && !row_alive(alive, row_a)) ++row_a;
            while (row_z > row_a && !row_alive(alive, row_z - 1)) --row_z;
            if (row_a >= row_z) break;
          }
        }
        tile_last_[tile] = kmax;
        for (int p = 0; p < TP; ++p) {
          const int x = x0 + (p % TW), y = y0 + (p / TW);
          if (x >= W_ || y >= H_) continue;
          const int64_t pix = (int64_t)y * W_ + x;
          for (int ch = 0; ch < C; ++ch) ov[pix * C + ch] = acc[ch * TP + p];
          od[pix] = D[p];
          oa[pix] = 1.f - T[p];
          tfinal_[pix] = T[p];
          last_[pix] = last[p];
        }
      }
    });
  }

  void composite_backward(const float* gv, const float* gd, const float* ga, int nthreads) {
    const float* vals = values_.data_ptr<float>();
    const int C = (int)C_;
    const int64_t stride = G_NFIXED + C_;
    // One contiguous run of tiles per thread, the runs cut where they hold equal work (the
    // entries each tile's forward composited, plus a fixed cost per tile): each part adds
    // into its own gradient buffer, so for a given thread count the sums are the same every
    // run.
    std::vector<int64_t> cut(nthreads + 1, ntiles_);
    {
      constexpr int64_t TILE_COST = 8;
      int64_t total = 0;
      for (int64_t t = 0; t < ntiles_; ++t) total += tile_last_[t] + 1 + TILE_COST;
      int64_t acc_w = 0, part = 1;
      cut[0] = 0;
      for (int64_t t = 0; t < ntiles_ && part < nthreads; ++t) {
        acc_w += tile_last_[t] + 1 + TILE_COST;
        while (part < nthreads && acc_w * nthreads >= total * part) cut[part++] = t + 1;
      }
    }
    at::parallel_for(0, nthreads, 1, [&](int64_t pb, int64_t pe) {
      for (int64_t part = pb; part < pe; ++part) {
        flush_denormals_on_worker();
        const int tid = (int)part;
        const int64_t tb = cut[part], te = cut[part + 1];
        float* grad = tgrad_[tid].data();
        if (!tdirty_[tid]) {
          std::memset(grad, 0, sizeof(float) * (size_t)N_ * stride);
          tdirty_[tid] = true;
        }
        std::vector<float> Bv((size_t)C * TP), GV((size_t)C * TP);
        alignas(64) float px[TP], py[TP], T[TP], Tf[TP], Bd[TP], GD[TP], GA[TP], w[TP], Ti[TP], inv[TP], dal[TP], Gs[TP], msk[TP];
        alignas(64) int32_t last[TP];
        for (int64_t tile = tb; tile < te; ++tile) {
          const int kmax = tile_last_[tile];
          if (kmax < 0) continue;
          const int x0 = (int)(tile % tx_) * TW, y0 = (int)(tile / tx_) * TH;
          for (int p = 0; p < TP; ++p) {
            const int x = x0 + (p % TW), y = y0 + (p / TW);
            px[p] = (float)x;
            py[p] = (float)y;
            if (x < W_ && y < H_) {
              const int64_t pix = (int64_t)y * W_ + x;
              T[p] = Tf[p] = tfinal_[pix];
              last[p] = last_[pix];
              GD[p] = gd[pix];
              GA[p] = ga[pix];
              for (int ch = 0; ch < C; ++ch) GV[ch * TP + p] = gv[pix * C + ch];
            } else {
              T[p] = Tf[p] = 1.f;
              last[p] = -1;
              GD[p] = GA[p] = 0.f;
              for (int ch = 0; ch < C; ++ch) GV[ch * TP + p] = 0.f;
            }
            Bd[p] = 0.f;
          }
          std::fill(Bv.begin(), Bv.end(), 0.f);
          int32_t row_last[TH];  // the last entry any pixel of each row composited
          for (int r = 0; r < TH; ++r) {
            int32_t m = -1;
            for (int c = 0; c < TW; ++c) m = std::max(m, last[r * TW + c]);
            row_last[r] = m;
          }
          const int32_t s0 = tile_start_[tile];
          for (int kl = kmax; kl >= 0; --kl) {
            const int32_t g = tile_list_[s0 + kl];
            const float* P = proj_.data() + 8 * g;
            const float u = P[0], v = P[1], a = P[2], b = P[3], c = P[4], z = P[5], o = P[6];
            // its rows in the tile, less those where every pixel stopped before this entry
            int rb = tile_rows_[s0 + kl] & 255, re = (tile_rows_[s0 + kl] >> 8) + 1;
            while (rb < re && row_last[rb] < kl) ++rb;
            while (re > rb && row_last[re - 1] < kl) --re;
            if (re <= rb) continue;
            const int pb = TW * rb, pe = TW * re;
            int any = 0;
            float sdz = 0.f;
  #pragma omp simd reduction(+ : any, sdz)
            for (int p = pb; p < pe; ++p) {
              const float dx = px[p] - u, dy = py[p] - v;
              const float power = -0.5f * (a * dx * dx + c * dy * dy) - b * dx * dy;
              const float G = std::exp(power);
              float al = std::min(ALPHA_MAX, o * G);
              const bool ok = (power <= 0.f) & (al >= ALPHA_MIN) & (kl <= last[p]);
              Gs[p] = G;
              msk[p] = (ok & (o * G <= ALPHA_MAX)) ? 1.f : 0.f;
              al = ok ? al : 0.f;
              const float iv = 1.f / (1.f - al);
              const float ti = T[p] * iv;
              const float ww = al * ti;
              inv[p] = iv;
              Ti[p] = ti;
              w[p] = ww;
              dal[p] = GD[p] * (z * ti - Bd[p] * iv) + GA[p] * Tf[p] * iv;
              Bd[p] += z * ww;
              sdz += GD[p] * ww;
              T[p] = ti;
              any += ok;
            }
            if (!any) continue;
            float* gr = grad + (int64_t)g * stride;
            gr[G_Z] += sdz;
            for (int ch = 0; ch < C; ++ch) {
              const float val = vals[(int64_t)g * C + ch];
              float* B = Bv.data() + ch * TP;
              const float* G = GV.data() + ch * TP;
              float sdv = 0.f;
  #pragma omp simd reduction(+ : sdv)
              for (int p = pb; p < pe; ++p) {
                sdv += G[p] * w[p];
                dal[p] += G[p] * (val * Ti[p] - B[p] * inv[p]);
                B[p] += val * w[p];
              }
              gr[G_NFIXED + ch] += sdv;
            }
            float su = 0.f, sv = 0.f, sa = 0.f, sb = 0.f, sc = 0.f, so = 0.f;
  #pragma omp simd reduction(+ : su, sv, sa, sb, sc, so)
            for (int p = pb; p < pe; ++p) {
              const float dx = px[p] - u, dy = py[p] - v;
              const float G = Gs[p];
              const float al = o * G;
              const float dA = msk[p] * dal[p];
              const float dp = dA * al;
              so += dA * G;
              su += dp * (a * dx + b * dy);
              sv += dp * (b * dx + c * dy);
              sa += dp * (-0.5f * dx * dx);
              sb += dp * (-dx * dy);
              sc += dp * (-0.5f * dy * dy);
            }
            gr[G_U] += su;
            gr[G_V] += sv;
            gr[G_A] += sa;
            gr[G_B] += sb;
            gr[G_C] += sc;
            gr[G_O] += so;
          }
        }
      }
    });
  }

  void project_backward(int nthreads) {
    const float* m = means_.data_ptr<float>();
    const float* q = quats_.data_ptr<float>();
    const float* s = scales_.data_ptr<float>();
    float* gm = g_means_.data_ptr<float>();
    float* gq = g_quats_.data_ptr<float>();
    float* gs = g_scales_.data_ptr<float>();
    float* go = g_opac_.data_ptr<float>();
    float* gvl = g_values_.data_ptr<float>();
    float* g2 = g_mean2d_.data_ptr<float>();
    const int C = (int)C_;
    const int64_t stride = G_NFIXED + C_;
    const float limx_lo = -(cx_ + 0.15f * W_) / fx_, limx_hi = (W_ - cx_ + 0.15f * W_) / fx_;
    const float limy_lo = -(cy_ + 0.15f * H_) / fy_, limy_hi = (H_ - cy_ + 0.15f * H_) / fy_;
    at::parallel_for(0, N_, 1024, [&](int64_t b0, int64_t e0) {
      flush_denormals_on_worker();
      std::vector<float> acc(stride);
      for (int64_t i = b0; i < e0; ++i) {
        std::fill(acc.begin(), acc.end(), 0.f);
        for (int t = 0; t < nthreads; ++t) {
          if (!tdirty_[t]) continue;
          const float* src = tgrad_[t].data() + i * stride;
          for (int64_t j = 0; j < stride; ++j) acc[j] += src[j];
        }
        for (int ch = 0; ch < C; ++ch) gvl[i * C + ch] = acc[G_NFIXED + ch];
        go[i] = acc[G_O];
        g2[2 * i] = acc[G_U];
        g2[2 * i + 1] = acc[G_V];
        float* gmi = gm + 3 * i;
        float* gqi = gq + 4 * i;
        float* gsi = gs + 3 * i;
        gmi[0] = gmi[1] = gmi[2] = 0.f;
        gqi[0] = gqi[1] = gqi[2] = gqi[3] = 0.f;
        gsi[0] = gsi[1] = gsi[2] = 0.f;
        if (!vis_[i]) continue;
        const float* p = m + 3 * i;
        const float xc = Rv_[0] * p[0] + Rv_[1] * p[1] + Rv_[2] * p[2] + tv_[0];
        const float yc = Rv_[3] * p[0] + Rv_[4] * p[1] + Rv_[5] * p[2] + tv_[1];
        const float zc = Rv_[6] * p[0] + Rv_[7] * p[1] + Rv_[8] * p[2] + tv_[2];
        const float iz = 1.f / zc;
        const float rx = xc * iz, ry = yc * iz;
        const bool clx = rx < limx_lo || rx > limx_hi, cly = ry < limy_lo || ry > limy_hi;
        const float txz = std::min(limx_hi, std::max(limx_lo, rx));
        const float tyz = std::min(limy_hi, std::max(limy_lo, ry));
        const float J00 = fx_ * iz, J02 = -fx_ * txz * iz, J11 = fy_ * iz, J12 = -fy_ * tyz * iz;
        float Rq[9];
        quat_to_rot(q + 4 * i, Rq);
        const float* sc3 = s + 3 * i;
        float M[9];
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) M[r * 3 + c] = Rq[r * 3 + c] * sc3[c];
        float S[9];
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) S[r * 3 + c] = M[r * 3] * M[c * 3] + M[r * 3 + 1] * M[c * 3 + 1] + M[r * 3 + 2] * M[c * 3 + 2];
        float Tm[6];
        for (int c = 0; c < 3; ++c) {
          Tm[c] = J00 * Rv_[c] + J02 * Rv_[6 + c];
          Tm[3 + c] = J11 * Rv_[3 + c] + J12 * Rv_[6 + c];
        }
        // Sigma2 = T S T^T + dilation
        float TS[6];
        for (int r = 0; r < 2; ++r)
          for (int c = 0; c < 3; ++c) TS[r * 3 + c] = Tm[r * 3] * S[c] + Tm[r * 3 + 1] * S[3 + c] + Tm[r * 3 + 2] * S[6 + c];
        const float A = TS[0] * Tm[0] + TS[1] * Tm[1] + TS[2] * Tm[2] + DILATE;
        const float B = TS[0] * Tm[3] + TS[1] * Tm[4] + TS[2] * Tm[5];
        const float Cc = TS[3] * Tm[3] + TS[4] * Tm[4] + TS[5] * Tm[5] + DILATE;
        const float idet = 1.f / (A * Cc - B * B);
        const float qa = Cc * idet, qb = -B * idet, qc = A * idet;
        // dL/dQ as a symmetric matrix; b appears twice in Q
        const float Ga = acc[G_A], Gb = 0.5f * acc[G_B], Gc = acc[G_C];
        // H = -Q G Q
        const float QG00 = qa * Ga + qb * Gb, QG01 = qa * Gb + qb * Gc;
        const float QG10 = qb * Ga + qc * Gb, QG11 = qb * Gb + qc * Gc;
        const float H00 = -(QG00 * qa + QG01 * qb);
        const float H01 = -(QG00 * qb + QG01 * qc);
        const float H11 = -(QG10 * qb + QG11 * qc);
        const float Hm[4] = {H00, H01, H01, H11};
        // dL/dS = T^T H T (3x3)
        float HT[6];
        for (int r = 0; r < 2; ++r)
          for (int c = 0; c < 3; ++c) HT[r * 3 + c] = Hm[r * 2] * Tm[c] + Hm[r * 2 + 1] * Tm[3 + c];
        float dS[9];
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) dS[r * 3 + c] = Tm[r] * HT[c] + Tm[3 + r] * HT[3 + c];
        // dL/dT = 2 H T S (2x3)
        float dT[6];
        for (int r = 0; r < 2; ++r)
          for (int c = 0; c < 3; ++c) dT[r * 3 + c] = 2.f * (HT[r * 3] * S[c] + HT[r * 3 + 1] * S[3 + c] + HT[r * 3 + 2] * S[6 + c]);
        // dL/dJ = dT W^T, only the 4 non-zero entries of J matter
        const float dJ00 = dT[0] * Rv_[0] + dT[1] * Rv_[1] + dT[2] * Rv_[2];
        const float dJ02 = dT[0] * Rv_[6] + dT[1] * Rv_[7] + dT[2] * Rv_[8];
        const float dJ11 = dT[3] * Rv_[3] + dT[4] * Rv_[4] + dT[5] * Rv_[5];
        const float dJ12 = dT[3] * Rv_[6] + dT[4] * Rv_[7] + dT[5] * Rv_[8];
        const float iz2 = iz * iz;
        float dxc = acc[G_U] * fx_ * iz;
        float dyc = acc[G_V] * fy_ * iz;
        float dzc = acc[G_Z] - acc[G_U] * fx_ * xc * iz2 - acc[G_V] * fy_ * yc * iz2;
        dzc += dJ00 * (-fx_ * iz2) + dJ11 * (-fy_ * iz2);
        if (clx) {
          dzc += dJ02 * (fx_ * txz * iz2);
        } else {
          dxc += dJ02 * (-fx_ * iz2);
          dzc += dJ02 * (2.f * fx_ * xc * iz2 * iz);
        }
        if (cly) {
          dzc += dJ12 * (fy_ * tyz * iz2);
        } else {
          dyc += dJ12 * (-fy_ * iz2);
          dzc += dJ12 * (2.f * fy_ * yc * iz2 * iz);
        }
        for (int c = 0; c < 3; ++c) gmi[c] = Rv_[c] * dxc + Rv_[3 + c] * dyc + Rv_[6 + c] * dzc;
        // S = M M^T: dM = 2 dS M (dS symmetrised)
        float dSs[9];
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) dSs[r * 3 + c] = 0.5f * (dS[r * 3 + c] + dS[c * 3 + r]);
        float dM[9];
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) dM[r * 3 + c] = 2.f * (dSs[r * 3] * M[c] + dSs[r * 3 + 1] * M[3 + c] + dSs[r * 3 + 2] * M[6 + c]);
        float dR[9];
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) {
            gsi[c] += dM[r * 3 + c] * Rq[r * 3 + c];
            dR[r * 3 + c] = dM[r * 3 + c] * sc3[c];
          }
        const float* qq = q + 4 * i;
        const float w = qq[0], x = qq[1], y = qq[2], z = qq[3];
        gqi[0] = 2.f * (-z * dR[1] + y * dR[2] + z * dR[3] - x * dR[5] - y * dR[6] + x * dR[7]);
        gqi[1] = 2.f * (y * dR[1] + z * dR[2] + y * dR[3] - 2.f * x * dR[4] - w * dR[5] + z * dR[6] + w * dR[7] - 2.f * x * dR[8]);
        gqi[2] = 2.f * (-2.f * y * dR[0] + x * dR[1] + w * dR[2] + x * dR[3] + z * dR[5] - w * dR[6] + z * dR[7] - 2.f * y * dR[8]);
        gqi[3] = 2.f * (-2.f * z * dR[0] - w * dR[1] + x * dR[2] + w * dR[3] - 2.f * z * dR[4] + y * dR[5] + x * dR[6] + y * dR[7]);
      }
    });
  }

  // inputs of the last forward
  torch::Tensor means_, quats_, scales_, opac_, values_;
  int64_t N_ = -1, C_ = 0;
  float Rv_[9] = {0}, tv_[3] = {0};
  float fx_ = 1, fy_ = 1, cx_ = 0, cy_ = 0, near_ = 0.01f;
  int W_ = 0, H_ = 0, tx_ = 0, ty_ = 0, ntiles_ = 0;
  // projection
  std::vector<float> proj_;
  std::vector<int> radius_;
  std::vector<uint8_t> vis_;
  // sorting and binning
  std::vector<uint32_t> keys_, tmp_keys_;
  std::vector<int32_t> order_, tmp_order_, tile_start_, tile_list_, tile_last_;
  std::vector<std::vector<int32_t>> part_rows_;  // sort_and_bin: per part, the rows of each column it visits
  std::vector<int32_t> part_counts_;  // sort_and_bin: per part and tile, entries, then write positions
  std::vector<uint16_t> tile_rows_;  // per tile-list entry: first row | last row << 8, in the tile
  std::vector<BinRecord> bins_;  // per Gaussian, for sort_and_bin
  size_t nvis_ = 0;
  // per pixel
  std::vector<float> tfinal_;
  std::vector<int32_t> last_;
  torch::Tensor out_vals_, out_depth_, out_alpha_;
  // backward
  std::vector<std::vector<float>> tgrad_;
  std::vector<uint8_t> tdirty_;
  torch::Tensor g_means_, g_quats_, g_scales_, g_opac_, g_values_, g_mean2d_;
};

// ---------------------------------------------------------------------------------------
// Separable blur of `planes` (H,W) planes with the 2R+1 taps w (zero padding): in -> out,
// through tmp (all planes * H * W floats). Rows and planes are independent: in parallel.
void blur_planes(const float* in, float* tmp, float* out, int planes, int H, int W, const float* w, int R) {
  // Horizontal pass. Every output is sum_k w[k] src[x + k], accumulated from 0 in the order
  // k = -R..R (taps outside the row skipped): the columns whose window lies inside the row
  // are done tap by tap across the whole row (a loop the compiler vectorises over x), the
  // few near the ends one by one, with the same order of additions either way.
  at::parallel_for(0, (int64_t)planes * H, 16, [&](int64_t b, int64_t e) {
    flush_denormals_on_worker();
    const int xa = std::min(R, W), xb = std::max(xa, W - R);  // [xa, xb): the full window fits
    for (int64_t r = b; r < e; ++r) {
      const float* src = in + r * W;
      float* dst = tmp + r * W;
      for (int x = 0; x < W; ++x) {
        if (x == xa) x = xb;
        if (x >= W) break;
        float acc = 0.f;
        const int k0 = std::max(-R, -x), k1 = std::min(R, W - 1 - x);
        for (int k = k0; k <= k1; ++k) acc += w[k + R] * src[x + k];
        dst[x] = acc;
      }
      for (int x = xa; x < xb; ++x) dst[x] = 0.f;
      for (int k = -R; k <= R; ++k) {
        const float wk = w[k + R];
        const float* s = src + k;
#pragma omp simd
        for (int x = xa; x < xb; ++x) dst[x] += wk * s[x];
      }
    }
  });
  at::parallel_for(0, (int64_t)planes * H, 16, [&](int64_t b, int64_t e) {
    flush_denormals_on_worker();
    for (int64_t r = b; r < e; ++r) {
      const int pl = (int)(r / H), y = (int)(r % H);
      float* dst = out + r * W;
      for (int x = 0; x < W; ++x) dst[x] = 0.f;
      const int k0 = std::max(-R, -y), k1 = std::min(R, H - 1 - y);
      for (int k = k0; k <= k1; ++k) {
        const float wk = w[k + R];
        const float* src = tmp + ((int64_t)pl * H + y + k) * W;
#pragma omp simd
        for (int x = 0; x < W; ++x) dst[x] += wk * src[x];
      }
    }
  });
}

// Photometric loss: (1 - lambda) * L1 + lambda * (1 - SSIM) between two (H,W,C) images, with
// SSIM over an 11-tap Gaussian window (sigma 1.5, zero padding), and its gradient with
// respect to the first image. The reference image's part (its planes and their blurred means
// and squares) does not change while an image is fitted to it: `photometric_reference`
// computes it once, `photometric_loss_ref` takes it.

constexpr int SSIM_R = 5;
constexpr int64_t LOSS_BLK = 8192;  // elementwise passes: blocks of this many values

struct SsimWindow {
  float w[2 * SSIM_R + 1];
  SsimWindow() {
    float ws = 0.f;
    for (int k = -SSIM_R; k <= SSIM_R; ++k) ws += (w[k + SSIM_R] = std::exp(-0.5f * k * k / (1.5f * 1.5f)));
    for (int k = 0; k <= 2 * SSIM_R; ++k) w[k] /= ws;
  }
};

// (3, C, H, W): the reference's planes, their blurred values and blurred squares.
torch::Tensor photometric_reference(torch::Tensor ref) {
  TORCH_CHECK(ref.dim() == 3, "ref must be (H,W,C)");
  FlushDenormals ftz;
  const int H = (int)ref.size(0), W = (int)ref.size(1), C = (int)ref.size(2);
  const int64_t n = (int64_t)C * H * W;
  auto out = torch::empty({3, C, H, W}, torch::kFloat32);
  float* o = out.data_ptr<float>();
  auto Y = ref.to(torch::kFloat32).permute({2, 0, 1}).contiguous();
  const float* y = Y.data_ptr<float>();
  std::vector<float> in(2 * n), tmp(2 * n);
  at::parallel_for(0, (n + LOSS_BLK - 1) / LOSS_BLK, 1, [&](int64_t b0, int64_t b1) {
    flush_denormals_on_worker();
    for (int64_t i = b0 * LOSS_BLK, e = std::min(n, b1 * LOSS_BLK); i < e; ++i) {
      o[i] = y[i];
      in[i] = y[i];
      in[n + i] = y[i] * y[i];
    }
  });
  const SsimWindow win;
  blur_planes(in.data(), tmp.data(), o + n, 2 * C, H, W, win.w, SSIM_R);
  return out;
}

std::vector<torch::Tensor> photometric_loss_ref(torch::Tensor img, torch::Tensor refstats, double ssim_weight) {
  TORCH_CHECK(img.dim() == 3, "img must be (H,W,C)");
  const int H = (int)img.size(0), W = (int)img.size(1), C = (int)img.size(2);
  TORCH_CHECK(refstats.dim() == 4 && refstats.size(0) == 3 && refstats.size(1) == C && refstats.size(2) == H && refstats.size(3) == W,
              "refstats must be photometric_reference() of an image the size of img");
  FlushDenormals ftz;
  auto X = img.to(torch::kFloat32).permute({2, 0, 1}).contiguous();
  auto RS = refstats.to(torch::kFloat32).contiguous();
  const int64_t n = (int64_t)C * H * W;
  const float* x = X.data_ptr<float>();
  const float* y = RS.data_ptr<float>();
  const float* mu_y = y + n;      // blurred reference
  const float* e_yy = y + 2 * n;  // blurred squares of the reference
  const SsimWindow win;
  // scratch kept between calls (every element read is written first in each call)
  static thread_local std::vector<float> in_buf, tmp_buf, bl_buf;
  if ((int64_t)in_buf.size() < 3 * n) {
    in_buf.resize(3 * n);
    tmp_buf.resize(3 * n);
    bl_buf.resize(3 * n);
  }
  float* in = in_buf.data();
  float* tmp = tmp_buf.data();
  float* bl = bl_buf.data();
  // Elementwise passes in blocks, in parallel; the two sums are added per block and the
  // blocks' sums in block order, so the loss does not depend on the threads.
  const int64_t nblk = (n + LOSS_BLK - 1) / LOSS_BLK;
  at::parallel_for(0, nblk, 1, [&](int64_t b0, int64_t b1) {
    flush_denormals_on_worker();
    for (int64_t i = b0 * LOSS_BLK, e = std::min(n, b1 * LOSS_BLK); i < e; ++i) {
      in[i] = x[i];
      in[n + i] = x[i] * x[i];
      in[2 * n + i] = x[i] * y[i];
    }
  });
  blur_planes(in, tmp, bl, 3 * C, H, W, win.w, SSIM_R);  // E[x], E[x^2], E[xy]
  const float c1 = 1e-4f, c2 = 9e-4f;
  const float lam = (float)ssim_weight;
  const float invn = 1.f / (float)n;
  // per-pixel partials of the mean SSIM w.r.t. mu_x, E[x^2], E[xy]
  std::vector<double> ssim_part(nblk), l1_part(nblk);
  at::parallel_for(0, nblk, 1, [&](int64_t b0, int64_t b1) {
    flush_denormals_on_worker();
    for (int64_t blk = b0; blk < b1; ++blk) {
      double ssim_sum = 0.0, l1_sum = 0.0;
      for (int64_t i = blk * LOSS_BLK, e = std::min(n, (blk + 1) * LOSS_BLK); i < e; ++i) {
        const float m1 = bl[i], m2 = mu_y[i];
        const float sxx = bl[n + i] - m1 * m1, syy = e_yy[i] - m2 * m2, sxy = bl[2 * n + i] - m1 * m2;
        const float A1 = 2.f * m1 * m2 + c1, A2 = 2.f * sxy + c2, B1 = m1 * m1 + m2 * m2 + c1, B2 = sxx + syy + c2;
        const float iB = 1.f / (B1 * B2);
        const float S = A1 * A2 * iB;
        ssim_sum += S;
        const float dmu = (2.f * m2 * A2 - 2.f * m2 * A1) * iB - S * (2.f * m1 / B1 - 2.f * m1 / B2);
        in[i] = dmu;
        in[n + i] = -S / B2;
        in[2 * n + i] = 2.f * A1 * iB;
        l1_sum += std::fabs(x[i] - y[i]);
      }
      ssim_part[blk] = ssim_sum;
      l1_part[blk] = l1_sum;
    }
  });
  double ssim_sum = 0.0, l1_sum = 0.0;
  for (int64_t blk = 0; blk < nblk; ++blk) {
    ssim_sum += ssim_part[blk];
    l1_sum += l1_part[blk];
  }
  blur_planes(in, tmp, bl, 3 * C, H, W, win.w, SSIM_R);
  auto G = torch::empty({C, H, W}, torch::kFloat32);
  float* g = G.data_ptr<float>();
  at::parallel_for(0, nblk, 1, [&](int64_t b0, int64_t b1) {
    flush_denormals_on_worker();
    for (int64_t i = b0 * LOSS_BLK, e = std::min(n, b1 * LOSS_BLK); i < e; ++i) {
      const float dssim = bl[i] + 2.f * x[i] * bl[n + i] + y[i] * bl[2 * n + i];
      const float d = x[i] - y[i];
      const float dl1 = d > 0.f ? 1.f : (d < 0.f ? -1.f : 0.f);
      g[i] = invn * ((1.f - lam) * dl1 - lam * dssim);
    }
  });
  const double loss = (1.0 - lam) * l1_sum / n + lam * (1.0 - ssim_sum / n);
  return {torch::full({}, loss, torch::kFloat32), G.permute({1, 2, 0}).contiguous(), torch::full({}, ssim_sum / n, torch::kFloat64)};
}

// The loss of one training view and its gradients with respect to the rasterizer's outputs:
// the image over the background, rgb = values + (1 - alpha) * bg, against the reference
// (photometric_loss_ref), plus depth_weight * sum(|depth - alpha * ref_depth| * mask) / nvalid
// when a reference depth is given (an empty tensor: none). The rendered depth is the
// alpha-weighted sum of the Gaussians' depths, which falls short of the surface wherever alpha
// is below 1: compared with ref_depth itself, the fit pushed every Gaussian a few millimetres
// behind the observed surface (4 mm on the default rig) to make up for it. Returns (loss, d values (H,W,C),
// d depth (H,W), d alpha (H,W)).
std::vector<torch::Tensor> view_loss(torch::Tensor values, torch::Tensor depth, torch::Tensor alpha, torch::Tensor bg,
                                     torch::Tensor refstats, double ssim_weight, torch::Tensor ref_depth,
                                     torch::Tensor mask, double depth_weight, double nvalid) {
  TORCH_CHECK(values.dim() == 3, "values must be (H,W,C)");
  const int64_t H = values.size(0), W = values.size(1), C = values.size(2), P = H * W;
  TORCH_CHECK(alpha.numel() == P && depth.numel() == P, "depth and alpha must be (H,W)");
  TORCH_CHECK(bg.numel() == C, "bg must have one value per channel");
  FlushDenormals ftz;
  auto V = values.to(torch::kFloat32).contiguous();
  auto A = alpha.to(torch::kFloat32).contiguous();
  auto B = bg.to(torch::kFloat32).contiguous();
  const float* v = V.data_ptr<float>();
  const float* a = A.data_ptr<float>();
  const float* b = B.data_ptr<float>();
  auto rgb = torch::empty({H, W, C}, torch::kFloat32);
  float* r = rgb.data_ptr<float>();
  const int64_t nblk = (P + LOSS_BLK - 1) / LOSS_BLK;
  at::parallel_for(0, nblk, 1, [&](int64_t b0, int64_t b1) {
    flush_denormals_on_worker();
    for (int64_t i = b0 * LOSS_BLK, e = std::min(P, b1 * LOSS_BLK); i < e; ++i) {
      const float t = 1.f - a[i];
      for (int64_t c = 0; c < C; ++c) r[i * C + c] = v[i * C + c] + t * b[c];
    }
  });
  auto out = photometric_loss_ref(rgb, refstats, ssim_weight);
  const float* g = out[1].data_ptr<float>();  // d loss / d rgb (H,W,C)
  auto g_alpha = torch::empty({H, W}, torch::kFloat32);
  auto g_depth = torch::zeros({H, W}, torch::kFloat32);
  float* ga = g_alpha.data_ptr<float>();
  float* gd = g_depth.data_ptr<float>();
  const bool with_depth = ref_depth.numel() > 0 && nvalid > 0;
  torch::Tensor D, RD, M;
  const float *d = nullptr, *rd = nullptr, *m = nullptr;
  if (with_depth) {
    TORCH_CHECK(ref_depth.numel() == P && mask.numel() == P, "ref_depth and mask must be (H,W)");
    D = depth.to(torch::kFloat32).contiguous();
    RD = ref_depth.to(torch::kFloat32).contiguous();
    M = mask.to(torch::kFloat32).contiguous();
    d = D.data_ptr<float>();
    rd = RD.data_ptr<float>();
    m = M.data_ptr<float>();
  }
  const float kd = (float)(depth_weight / std::max(nvalid, 1.0));
  std::vector<double> dpart(nblk, 0.0);
  at::parallel_for(0, nblk, 1, [&](int64_t b0, int64_t b1) {
    flush_denormals_on_worker();
    for (int64_t blk = b0; blk < b1; ++blk) {
      double dsum = 0.0;
      for (int64_t i = blk * LOSS_BLK, e = std::min(P, (blk + 1) * LOSS_BLK); i < e; ++i) {
        float s = 0.f;
        for (int64_t c = 0; c < C; ++c) s += g[i * C + c] * b[c];
        ga[i] = -s;
        if (with_depth) {
          const float diff = d[i] - a[i] * rd[i];
          dsum += std::fabs(diff) * m[i];
          const float sg = m[i] * kd * (diff > 0.f ? 1.f : (diff < 0.f ? -1.f : 0.f));
          gd[i] = sg;
          ga[i] -= sg * rd[i];
        }
      }
      dpart[blk] = dsum;
    }
  });
  double dsum = 0.0;
  for (int64_t blk = 0; blk < nblk; ++blk) dsum += dpart[blk];
  const double loss = out[0].item<double>() + (with_depth ? depth_weight * dsum / nvalid : 0.0);
  return {torch::full({}, loss, torch::kFloat32), out[1], g_depth, g_alpha};
}

// Keep freed memory in the process: on these machines returning pages to the host and
// touching them again made steady-state PyTorch loops several times slower.
bool retain_freed_memory() {
#if defined(__GLIBC__)
  mallopt(M_MMAP_THRESHOLD, 256 * 1024 * 1024);
  mallopt(M_TRIM_THRESHOLD, 1024 * 1024 * 1024);
  return true;
#else
  return false;
#endif
}

}  // namespace

PYBIND11_MODULE(TORCH_EXTENSION_NAME, m) {
  m.doc() = "forecast-gs CPU Gaussian rasterizer";
  pybind11::class_<View>(m, "View")
      .def(pybind11::init<>())
      .def("forward", &View::forward)
      .def("backward", &View::backward)
      .def("stats", &View::stats)
      .def("radii", &View::radii);
  m.def("retain_freed_memory", &retain_freed_memory);
  m.def("photometric_reference", &photometric_reference);
  m.def("photometric_loss_ref", &photometric_loss_ref);
  m.def("view_loss", &view_loss);
  m.def("tile_size", []() { return std::vector<int>{TW, TH}; });
}
