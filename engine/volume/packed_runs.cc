#include "engine/volume/packed_runs.h"

#include <algorithm>
#include <cstring>

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#define SKINMAP_PACKED_RUNS_AVX512 1
#if !defined(__clang__)
// GCC 12 flags the undefined source operand inside its own AVX-512 intrinsics.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#endif

namespace skinmap {
namespace {

inline std::uint32_t voxel_at(const PackedRow& r, std::int64_t q0, std::int64_t q1, std::int64_t q2) {
  // Modulo 2^32, which the true index (below 2^32) survives.
  return static_cast<std::uint32_t>(q2 >> 32) * r.nxy + static_cast<std::uint32_t>(q1 >> 32) * r.nx +
         static_cast<std::uint32_t>(q0 >> 32);
}

#ifdef SKINMAP_PACKED_RUNS_AVX512
// 16 pixels per step: their voxels (the high halves of 64-bit positions), a run start
// wherever the voxel differs from the previous pixel's, the running totals by an
// in-register prefix sum, and both compressed to the run lists.
__attribute__((target("avx512f,avx512bw,avx512vl"))) std::size_t walk_avx512(const PackedRow& r,
                                                                              std::uint32_t* voxel,
                                                                              std::uint32_t* start,
                                                                              std::uint32_t& running) {
  if (r.count <= 0) return 0;
  __m512i lo[3], hi[3], step16[3];
  for (int a = 0; a < 3; ++a) {
    alignas(64) std::int64_t lanes[16];
    for (int i = 0; i < 16; ++i) lanes[i] = r.q[a] + i * r.step[a];
    lo[a] = _mm512_load_si512(lanes);
    hi[a] = _mm512_load_si512(lanes + 8);
    step16[a] = _mm512_set1_epi64(16 * r.step[a]);
  }
  const __m512i high_halves = _mm512_set_epi32(31, 29, 27, 25, 23, 21, 19, 17, 15, 13, 11, 9, 7, 5, 3, 1);
  const __m512i nx = _mm512_set1_epi32(static_cast<int>(r.nx));
  const __m512i nxy = _mm512_set1_epi32(static_cast<int>(r.nxy));
  const __m512i pixel = _mm512_set1_epi32(static_cast<int>(kPackedPixel));
  const __m512i last_lane = _mm512_set1_epi32(15);
  const __m512i zero = _mm512_setzero_si512();
  // The lane before pixel 0 holds a voxel unlike pixel 0's, so pixel 0 starts a run.
  __m512i previous = _mm512_set1_epi32(static_cast<int>(~voxel_at(r, r.q[0], r.q[1], r.q[2])));
  __m512i total = _mm512_set1_epi32(static_cast<int>(running));
  std::size_t k = 0;
  for (int x = 0; x < r.count; x += 16) {
    const int m = std::min(16, r.count - x);
    const __mmask16 valid = m == 16 ? static_cast<__mmask16>(0xffff) : static_cast<__mmask16>((1u << m) - 1u);
    const __m512i own =
        _mm512_maskz_add_epi32(valid, _mm512_cvtepu8_epi32(_mm_maskz_loadu_epi8(valid, r.pixels + x)), pixel);
    __m512i sum = _mm512_add_epi32(own, _mm512_alignr_epi32(own, zero, 15));
    sum = _mm512_add_epi32(sum, _mm512_alignr_epi32(sum, zero, 14));
    sum = _mm512_add_epi32(sum, _mm512_alignr_epi32(sum, zero, 12));
    sum = _mm512_add_epi32(sum, _mm512_alignr_epi32(sum, zero, 8));
    const __m512i starts = _mm512_add_epi32(total, _mm512_sub_epi32(sum, own));
    total = _mm512_add_epi32(total, _mm512_permutexvar_epi32(last_lane, sum));
    const __m512i c0 = _mm512_permutex2var_epi32(lo[0], high_halves, hi[0]);
    const __m512i c1 = _mm512_permutex2var_epi32(lo[1], high_halves, hi[1]);
    const __m512i c2 = _mm512_permutex2var_epi32(lo[2], high_halves, hi[2]);
    const __m512i v =
        _mm512_add_epi32(_mm512_add_epi32(c0, _mm512_mullo_epi32(c1, nx)), _mm512_mullo_epi32(c2, nxy));
    const __mmask16 change = _mm512_mask_cmpneq_epu32_mask(valid, v, _mm512_alignr_epi32(v, previous, 15));
    _mm512_storeu_si512(voxel + k, _mm512_maskz_compress_epi32(change, v));
    _mm512_storeu_si512(start + k, _mm512_maskz_compress_epi32(change, starts));
    k += static_cast<std::size_t>(__builtin_popcount(change));
    previous = v;
    for (int a = 0; a < 3; ++a) {
      lo[a] = _mm512_add_epi64(lo[a], step16[a]);
      hi[a] = _mm512_add_epi64(hi[a], step16[a]);
    }
  }
  running = static_cast<std::uint32_t>(_mm512_cvtsi512_si32(total));
  return k;
}

__attribute__((target("avx512f,avx512bw,avx512vl"))) std::int64_t finish_avx512(float* packed, std::uint8_t* grey,
                                                                                std::size_t n) {
  const __m512i sum_mask = _mm512_set1_epi32(static_cast<int>(kPackedPixel - 1));
  const __m512 one = _mm512_set1_ps(1.0f), top = _mm512_set1_ps(255.0f), half = _mm512_set1_ps(0.5f);
  std::int64_t hit = 0;
  std::size_t v = 0;
  for (; v + 16 <= n; v += 16) {
    const __m512i p = _mm512_loadu_si512(packed + v);
    const __m512 w = _mm512_cvtepi32_ps(_mm512_srli_epi32(p, kPackedCountShift));
    const __m512 mean = _mm512_div_ps(_mm512_cvtepi32_ps(_mm512_and_si512(p, sum_mask)), _mm512_max_ps(w, one));
    // min(mean, 255) is std::min(255.0f, mean); truncation as the scalar cast.
    const __m512i g = _mm512_cvttps_epi32(_mm512_add_ps(_mm512_min_ps(mean, top), half));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(grey + v), _mm512_cvtepi32_epi8(g));
    _mm512_storeu_ps(packed + v, w);
    hit += __builtin_popcount(_mm512_test_epi32_mask(p, p));
  }
  return hit + finish_packed_voxels_scalar(packed + v, grey + v, n - v);
}
#endif

}  // namespace

std::int64_t finish_packed_voxels_scalar(float* packed, std::uint8_t* grey, std::size_t n) {
  std::int64_t hit = 0;
  for (std::size_t v = 0; v < n; ++v) {
    std::uint32_t p;
    std::memcpy(&p, packed + v, sizeof p);
    const float w = static_cast<float>(static_cast<int>(p >> kPackedCountShift));
    const float mean = static_cast<float>(static_cast<int>(p & (kPackedPixel - 1))) / std::max(w, 1.0f);
    grey[v] = static_cast<std::uint8_t>(static_cast<int>(std::min(255.0f, mean) + 0.5f));
    packed[v] = w;
    hit += p != 0;
  }
  return hit;
}

std::int64_t finish_packed_voxels(float* packed, std::uint8_t* grey, std::size_t n) {
#ifdef SKINMAP_PACKED_RUNS_AVX512
  static const bool avx512 = packed_row_walk_avx512() != nullptr;
  if (avx512) return finish_avx512(packed, grey, n);
#endif
  return finish_packed_voxels_scalar(packed, grey, n);
}

std::size_t walk_packed_row_scalar(const PackedRow& r, std::uint32_t* voxel, std::uint32_t* start,
                                   std::uint32_t& running) {
  if (r.count <= 0) return 0;
  std::int64_t q0 = r.q[0], q1 = r.q[1], q2 = r.q[2];
  const std::int64_t s0 = r.step[0], s1 = r.step[1], s2 = r.step[2];
  std::uint32_t previous = ~voxel_at(r, q0, q1, q2);
  std::uint32_t total = running;
  std::size_t k = 0;
  for (int x = 0; x < r.count; ++x) {
    const std::uint32_t v = voxel_at(r, q0, q1, q2);
    q0 += s0;
    q1 += s1;
    q2 += s2;
    // Written every pixel, kept (k advances) only where a run starts.
    voxel[k] = v;
    start[k] = total;
    k += v != previous;
    previous = v;
    total += kPackedPixel + r.pixels[x];
  }
  running = total;
  return k;
}

PackedRowWalk packed_row_walk_avx512() {
#ifdef SKINMAP_PACKED_RUNS_AVX512
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vl"))
    return &walk_avx512;
#endif
  return nullptr;
}

PackedRowWalk packed_row_walk() {
  static const PackedRowWalk walk = [] {
    const PackedRowWalk fast = packed_row_walk_avx512();
    return fast != nullptr ? fast : &walk_packed_row_scalar;
  }();
  return walk;
}

}  // namespace skinmap
