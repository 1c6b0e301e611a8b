// Draco side of bench/sc3dmc.sh: draco_bench RAW QBITS RUNS
//
// RAW is the mesh written by sc3dmc_bench ("n t", float32 xyz, uint32
// indices).  Encodes it with Draco's library (positions only, QBITS
// quantization bits, compression level 7 = the draco_encoder default), then
// decodes it RUNS times through draco::Decoder, and prints the same
// key=value figures as sc3dmc_bench.  Peak memory of one decode is counted
// by replacing the global operator new/delete (Draco allocates through them).
#include <algorithm>
#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <vector>

#include "draco/compression/decode.h"
#include "draco/compression/encode.h"
#include "draco/mesh/mesh.h"

static size_t live_bytes, peak_bytes;

void *operator new(size_t size)
{
    size_t *p = static_cast<size_t *>(std::malloc(size + sizeof(size_t) * 2));
    if (!p)
        throw std::bad_alloc();
    p[0] = size;
    live_bytes += size;
    peak_bytes = std::max(peak_bytes, live_bytes);
    return p + 2;
}

void operator delete(void *ptr) noexcept
{
    if (!ptr)
        return;
    size_t *p = static_cast<size_t *>(ptr) - 2;
    live_bytes -= p[0];
    std::free(p);
}

void operator delete(void *ptr, size_t) noexcept { operator delete(ptr); }

// Thread CPU time and wall time, as sc3dmc_bench measures.
static double clock_ms(clockid_t clock)
{
    timespec ts;
    clock_gettime(clock, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec / 1e6;
}

static double now_ms() { return clock_ms(CLOCK_THREAD_CPUTIME_ID); }

static double median(std::vector<double> v)
{
    std::sort(v.begin(), v.end());
    size_t n = v.size();
    return n % 2 ? v[n / 2] : (v[n / 2 - 1] + v[n / 2]) / 2;
}

int main(int argc, char **argv)
{
    if (argc < 4)
        return 2;
    FILE *f = std::fopen(argv[1], "rb");
    uint32_t hdr[2];
    if (!f || std::fread(hdr, sizeof hdr, 1, f) != 1)
        return 1;
    std::vector<float> coords(3 * size_t(hdr[0]));
    std::vector<uint32_t> tris(3 * size_t(hdr[1]));
    if (std::fread(coords.data(), 12, hdr[0], f) != hdr[0] ||
        std::fread(tris.data(), 12, hdr[1], f) != hdr[1])
        return 1;
    std::fclose(f);
    int qbits = std::atoi(argv[2]), runs = std::max(1, std::atoi(argv[3]));

    draco::Mesh mesh;
    mesh.set_num_points(hdr[0]);
    draco::GeometryAttribute pos;
    pos.Init(draco::GeometryAttribute::POSITION, nullptr, 3, draco::DT_FLOAT32, false,
             sizeof(float) * 3, 0);
    int id = mesh.AddAttribute(pos, true, hdr[0]);
    for (uint32_t v = 0; v < hdr[0]; v++)
        mesh.attribute(id)->SetAttributeValue(draco::AttributeValueIndex(v), &coords[3 * v]);
    for (uint32_t t = 0; t < hdr[1]; t++) {
        draco::Mesh::Face face = {draco::PointIndex(tris[3 * t]), draco::PointIndex(tris[3 * t + 1]),
                                  draco::PointIndex(tris[3 * t + 2])};
        mesh.AddFace(face);
    }

    std::vector<double> enc, dec, wall;
    draco::EncoderBuffer buffer;
    for (int i = 0; i < runs; i++) {
        draco::Encoder encoder;
        encoder.SetAttributeQuantization(draco::GeometryAttribute::POSITION, qbits);
        encoder.SetSpeedOptions(3, 3);  // compression level 7
        buffer.Clear();
        double t0 = now_ms();
        if (!encoder.EncodeMeshToBuffer(mesh, &buffer).ok())
            return 1;
        enc.push_back(now_ms() - t0);
    }
    size_t before = 0;
    for (int i = 0; i < runs; i++) {
        draco::DecoderBuffer in;
        in.Init(buffer.data(), buffer.size());
        draco::Decoder decoder;
        if (i == 0) {
            before = live_bytes;
            peak_bytes = live_bytes;
        }
        double t0 = now_ms(), w0 = clock_ms(CLOCK_MONOTONIC);
        auto res = decoder.DecodeMeshFromBuffer(&in);
        dec.push_back(now_ms() - t0);
        wall.push_back(clock_ms(CLOCK_MONOTONIC) - w0);
        if (!res.ok())
            return 1;
    }
    double dms = median(dec);
    std::printf("vertices=%u triangles=%u bytes=%zu bpv=%.2f encode_ms=%.2f decode_ms=%.2f "
                "decode_wall_ms=%.2f mtri_per_s=%.2f peak_bytes=%zu\n",
                hdr[0], hdr[1], buffer.size(), 8.0 * buffer.size() / hdr[0], median(enc), dms,
                median(wall), hdr[1] / dms / 1e3, peak_bytes - before);
    return 0;
}
