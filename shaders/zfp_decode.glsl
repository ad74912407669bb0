// SPDX-License-Identifier: MIT
// Decodes one 4x4x4 block of a zfp fixed-rate stream of floats, equal bit for bit to libzfp's
// zfp_decompress (zfp 1.0, lossy mode, ZFP_ROUND_NEVER). Integers are 32-bit only: zfp codes
// floats as int32 coefficients (32 bit planes), so no 64-bit type is needed.
// The includer defines BC_ZFP_WORD(i): uint word i of the payload (the little-endian halves of
// zfp's 64-bit stream words; bits are LSB first).
//
// A block is: a "nonzero" bit (0: the block is +0.0 and nothing follows), an 8-bit biased
// exponent emax, then bit planes 31..0 of the 64 negabinary coefficients in sequency order, each
// plane as the bits of the coefficients already significant followed by group tests, until the
// block's maxBits are spent. The coefficients go back to two's complement, to their place in the
// block, through the inverse lifting along z, y, x, and are scaled by 2^(emax - 30) as libzfp
// does in float, its subnormal and zero scale factors for emax < -96 included (zfpScale).


/// Where coefficient i of the sequency order goes in the block (x + 4y + 16z): ordered by
/// x + y + z, then x^2 + y^2 + z^2, in zfp's order for 3D.
const uint ZFP_PERM3[64] = uint[64](
    0u,
    1u, 4u, 16u,
    20u, 17u, 5u, 2u, 8u, 32u,
    21u, 6u, 18u, 24u, 9u, 33u, 36u, 3u, 12u, 48u,
    22u, 25u, 37u, 40u, 34u, 10u, 7u, 19u, 28u, 13u, 49u, 52u,
    41u, 38u, 26u, 23u, 29u, 53u, 11u, 35u, 44u, 14u, 50u, 56u,
    42u, 27u, 39u, 45u, 30u, 54u, 57u, 60u, 51u, 15u,
    43u, 46u, 58u, 61u, 55u, 31u,
    62u, 59u, 47u,
    63u);

/// A bit reader over the payload: the next word to load and the bits not yet consumed of the
/// last one (LSB first; bits above count are zero).
struct ZfpReader {
    uint word;
    uint buf;
    uint count;
};

ZfpReader zfpReaderAt(uint bit)
{
    uint s = bit & 31u;
    return ZfpReader((bit >> 5u) + 1u, BC_ZFP_WORD(bit >> 5u) >> s, 32u - s);
}

uint zfpReadBit(inout ZfpReader r)
{
    if (r.count == 0u) {
        r.buf = BC_ZFP_WORD(r.word);
        r.word++;
        r.count = 32u;
    }
    uint b = r.buf & 1u;
    r.buf >>= 1u;
    r.count--;
    return b;
}

/// The next n bits (0 <= n <= 32), the first read in bit 0. Loads a word only when it needs one.
uint zfpReadBits(inout ZfpReader r, uint n)
{
    uint v = r.buf;
    if (n > r.count) {
        uint w = BC_ZFP_WORD(r.word);
        r.word++;
        uint fromNext = n - r.count;  // 1..32, and r.count < 32
        v |= w << r.count;
        r.buf = fromNext == 32u ? 0u : w >> fromNext;
        r.count = 32u - fromNext;
    } else {
        r.buf = n == 32u ? 0u : r.buf >> n;
        r.count -= n;
    }
    return n == 32u ? v : v & ((1u << n) - 1u);
}


/// Reads the zeros that follow, at most limit (<= 63) of them, and the one that ends them if it
/// comes first; returns how many zeros, and in one whether the one was read. A word at a time:
/// a run of at most 63 bits spans at most three words.
uint zfpReadRun(inout ZfpReader r, uint limit, out bool one)
{
    uint zeros = 0u;
    one = false;
    for (uint t = 0u; t < 3u && !one && zeros < limit; ++t) {
        if (r.count == 0u) {
            r.buf = BC_ZFP_WORD(r.word);
            r.word++;
            r.count = 32u;
        }
        uint avail = min(r.count, limit - zeros);
        uint first = r.buf == 0u ? 32u : uint(findLSB(r.buf));
        uint used = first < avail ? first + 1u : avail;
        one = first < avail;
        zeros += first < avail ? first : avail;
        r.buf = used == 32u ? 0u : r.buf >> used;
        r.count -= used;
    }
    return zeros;
}

/// One stage of the transpose of a 32x32 bit matrix (row k is a[k], column c its bit c): swaps
/// the j x j blocks above and below the diagonal within each 2j x 2j block (mask: their columns).
void zfpTransposeStage(inout uint a[32], uint j, uint mask)
{
    for (uint q = 0u; q < 16u; ++q) {
        uint k = (q / j) * 2u * j + q % j;
        uint t = ((a[k] >> j) ^ a[k + j]) & mask;
        a[k] ^= t << j;
        a[k + j] ^= t;
    }
}

/// a[k] bit c becomes a[c] bit k.
void zfpTranspose(inout uint a[32])
{
    zfpTransposeStage(a, 16u, 0x0000ffffu);
    zfpTransposeStage(a, 8u, 0x00ff00ffu);
    zfpTransposeStage(a, 4u, 0x0f0f0f0fu);
    zfpTransposeStage(a, 2u, 0x33333333u);
    zfpTransposeStage(a, 1u, 0x55555555u);
}

/// zfp's inverse decorrelating lift of the four values at p[o], p[o + s], p[o + 2s], p[o + 3s]
/// (int32 arithmetic: wrapping adds, arithmetic right shifts).
void zfpInvLift(inout int p[64], uint o, uint s)
{
    int x = p[o], y = p[o + s], z = p[o + 2u * s], w = p[o + 3u * s];
    y += w >> 1;
    w -= y >> 1;
    y += w;
    w <<= 1;
    w -= y;
    z += x;
    x <<= 1;
    x -= z;
    y += z;
    z <<= 1;
    z -= y;
    w += x;
    x <<= 1;
    x -= w;
    p[o] = x;
    p[o + s] = y;
    p[o + 2u * s] = z;
    p[o + 3u * s] = w;
}

/// float(i) * 2^k as libzfp computes it in float: ldexpf(1, k) times float(i). For k < -149 that
/// factor underflows to zero, so values are zeros with the sign of i (-0.0 for i < 0); for
/// -149 <= k < -126 it is subnormal, and the product (an integer times 2^k, exact) may be too.
/// llvmpipe flushes subnormal operands and results, so there the product is built from bits.
float zfpScale(int i, int k)
{
    float f = float(i);
    if (k >= -126) return f * uintBitsToFloat(uint(k + 127) << 23u);
    uint a = floatBitsToUint(f);
    uint sign = a & 0x80000000u;
    a &= 0x7fffffffu;
    if (k < -149 || a == 0u) return uintBitsToFloat(sign);
    if (int(a >> 23u) + k >= 1) return uintBitsToFloat(sign | (a - (uint(-k) << 23u)));
    // a subnormal result: |i| < 2^(-126 - k) <= 2^23, so f == i and its significand is exact
    return uintBitsToFloat(sign | (uint(abs(i)) << uint(k + 149)));
}

/// Decodes the fixed-rate block of maxBits bits starting at bit firstBit of the payload into
/// v[x + 4y + 16z].
void zfpDecodeBlock(uint firstBit, uint maxBits, out float v[64])
{
    ZfpReader r = zfpReaderAt(firstBit);
    // A zero block (its first bit 0) reads nothing more: no planes, all coefficients 0, so every
    // value comes out +0.0. No early return: inlined into loops, straight-line code is safer.
    bool nonzero = zfpReadBit(r) != 0u;
    int emax = nonzero ? int(zfpReadBits(r, 8u)) - 127 : 0;

    // Bit planes, most significant first, into lo[k] and hi[k] (bit i: coefficient i, and
    // 32 + i, in plane k). n coefficients are significant so far: their bits come verbatim,
    // then group tests (1: another one is significant, 0: none left in this plane) each followed
    // by a unary run to it. zfp sets the bit a run ends at even when the budget runs out inside
    // the run. Every plane is visited (those past the budget stay zero), so no loop over bits.
    uint lo[32], hi[32];
    uint bits = nonzero ? maxBits - 9u : 0u;
    uint n = 0u;
    for (int k = 31; k >= 0; --k) {
        uint m = min(n, bits);
        bits -= m;
        uint xl = zfpReadBits(r, min(m, 32u));
        uint xh = m > 32u ? zfpReadBits(r, m - 32u) : 0u;
        bool more = true;
        while (more && n < 64u && bits > 0u) {
            bits--;
            if (zfpReadBit(r) == 0u) {
                more = false;
            } else {
                bool one;
                uint zeros = zfpReadRun(r, min(bits, 63u - n), one);
                bits -= zeros + (one ? 1u : 0u);
                n += zeros;
                if (n < 32u) xl |= 1u << n;
                else xh |= 1u << (n - 32u);
                n++;
            }
        }
        lo[k] = xl;
        hi[k] = xh;
    }
    zfpTranspose(lo);
    zfpTranspose(hi);

    // negabinary to two's complement, sequency order to block order
    int p[64];
    for (uint i = 0u; i < 64u; ++i) {
        uint u = i < 32u ? lo[i] : hi[i - 32u];
        p[ZFP_PERM3[i]] = int((u ^ 0xaaaaaaaau) - 0xaaaaaaaau);
    }

    for (uint y = 0u; y < 4u; ++y)
        for (uint x = 0u; x < 4u; ++x) zfpInvLift(p, x + 4u * y, 16u);
    for (uint x = 0u; x < 4u; ++x)
        for (uint z = 0u; z < 4u; ++z) zfpInvLift(p, 16u * z + x, 4u);
    for (uint z = 0u; z < 4u; ++z)
        for (uint y = 0u; y < 4u; ++y) zfpInvLift(p, 4u * y + 16u * z, 1u);

    for (uint i = 0u; i < 64u; ++i) v[i] = zfpScale(p[i], emax - 30);
}


/// A bound on the loop iterations zfpDecodeBlock runs for one block, loop exits counted: 32
/// planes (33), a group-test loop each (32 exits, at most 32 failed and 64 passed tests), a run
/// loop per passed test (at most 3 iterations and its exit), the transposes (2 x 5 x 17), the
/// fixed loops (65, 3 x 25, 65; counted though the compiler may unroll them). The same for every
/// rate: bits are read by the word.
const uint ZFP_DECODE_ITERATIONS = 33u + 32u + 96u + 64u * 4u + 170u + 65u + 75u + 65u;
