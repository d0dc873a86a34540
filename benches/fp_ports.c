// fp_ports.c: how many 256-bit operations of each kind this CPU runs per cycle, alone and
// beside FMAs (which pipes they share). Not part of the build; BENCHMARKS.md lists it.
//
//   gcc -O2 -mavx2 -mfma benches/fp_ports.c -o /tmp/fp_ports && /tmp/fp_ports
//
// Every loop runs 12 independent chains (no chain waits for another), so each figure is a
// throughput, not a latency. The clock is measured by a chain of dependent integer adds (one
// per cycle) before and after each loop, so the figures are per cycle whatever the current
// frequency (on a shared host a loop can still be slowed by the other guests: run it twice).
#include <stdio.h>
#include <time.h>

static double now(void) {
    struct timespec a;
    clock_gettime(CLOCK_MONOTONIC, &a);
    return a.tv_sec + a.tv_nsec * 1e-9;
}

#define CLOBBER "rcx", "xmm0", "xmm1", "xmm2", "xmm3", "xmm4", "xmm5", "xmm6", "xmm7", \
    "xmm8", "xmm9", "xmm10", "xmm11", "xmm12", "xmm13", "xmm14", "xmm15"
// Twelve chains of one operation: registers 0-11, inputs 14 and 15.
#define ONE(OP) OP(0) OP(1) OP(2) OP(3) OP(4) OP(5) OP(6) OP(7) OP(8) OP(9) OP(10) OP(11)
// Six FMA chains (0-5) beside six chains of another operation (6-11).
#define PAIR(OP) FMA(0) OP(6) FMA(1) OP(7) FMA(2) OP(8) FMA(3) OP(9) FMA(4) OP(10) FMA(5) OP(11)
// Twelve FMA chains (0-10, 12) beside one chain of a slow operation (11): 6 cycles per
// iteration if the slow operation leaves the FMA pipes free, more if it holds one of them.
#define MIX(OP) FMA(0) FMA(1) FMA(2) FMA(3) FMA(4) FMA(5) OP(11) FMA(6) FMA(7) FMA(8) FMA(9) FMA(10) FMA(12)
#define LOOP(BODY) __asm__ volatile("mov %0, %%rcx\n1:\n" BODY "dec %%rcx\njnz 1b\n" :: "r"(n) : CLOBBER)

#define FMA(i) "vfmadd231ps %%ymm14, %%ymm15, %%ymm" #i "\n"
#define MUL(i) "vmulps %%ymm14, %%ymm" #i ", %%ymm" #i "\n"
#define ADD(i) "vaddps %%ymm14, %%ymm" #i ", %%ymm" #i "\n"
#define MAX(i) "vmaxps %%ymm14, %%ymm" #i ", %%ymm" #i "\n"
#define CMP(i) "vcmpltps %%ymm14, %%ymm" #i ", %%ymm" #i "\n"
#define AND(i) "vandps %%ymm14, %%ymm" #i ", %%ymm" #i "\n"
#define BLEND(i) "vblendvps %%ymm13, %%ymm14, %%ymm" #i ", %%ymm" #i "\n"
#define RCP(i) "vrcpps %%ymm" #i ", %%ymm" #i "\n"
#define RSQRT(i) "vrsqrtps %%ymm" #i ", %%ymm" #i "\n"
#define SQRT(i) "vsqrtps %%ymm14, %%ymm" #i "\n"
#define DIV(i) "vdivps %%ymm15, %%ymm14, %%ymm" #i "\n"

// GHz, from a chain of dependent integer adds (one per cycle).
static double clock_ghz(void) {
    unsigned long x = 0, m = 100000000UL;
    double t = now();
    __asm__ volatile("mov %1, %%rcx\n1:\nadd $1, %0\nadd $1, %0\nadd $1, %0\nadd $1, %0\n"
                     "sub $4, %%rcx\njnz 1b\n" : "+r"(x) : "r"(m) : "rcx");
    return m / (now() - t) / 1e9;
}

int main(void) {
    const unsigned long n = 50000000UL;
    double t;
    for (int round = 0; round < 2; round++) {
        printf("round %d: operations per cycle (cycles per loop iteration)\n", round + 1);
        // The clock before and after each loop, averaged.
#define RUN(NAME, BODY, OPS) { double g0 = clock_ghz(); t = now(); LOOP(BODY); t = now() - t; \
        double g = (g0 + clock_ghz()) / 2; \
        printf("  %-16s %5.2f  (%5.2f; clock %.2f GHz)\n", NAME, (OPS) * (double)n / t / 1e9 / g, \
               t * g * 1e9 / n, g); }
        RUN("fma", ONE(FMA), 12)
        RUN("mul", ONE(MUL), 12)
        RUN("add", ONE(ADD), 12)
        RUN("max", ONE(MAX), 12)
        RUN("cmp", ONE(CMP), 12)
        RUN("blendv", ONE(BLEND), 12)
        RUN("rcp", ONE(RCP), 12)
        RUN("rsqrt", ONE(RSQRT), 12)
        RUN("sqrt", ONE(SQRT), 12)
        RUN("div", ONE(DIV), 12)
        RUN("fma + mul", PAIR(MUL), 12)
        RUN("fma + add", PAIR(ADD), 12)
        RUN("fma + max", PAIR(MAX), 12)
        RUN("fma + cmp", PAIR(CMP), 12)
        RUN("fma + and", PAIR(AND), 12)
        RUN("fma + blendv", PAIR(BLEND), 12)
        RUN("fma + rcp", PAIR(RCP), 12)
        RUN("fma + rsqrt", PAIR(RSQRT), 12)
        RUN("12 fma + sqrt", MIX(SQRT), 13)
        RUN("12 fma + div", MIX(DIV), 13)
        RUN("12 fma + rcp", MIX(RCP), 13)
    }
    return 0;
}
