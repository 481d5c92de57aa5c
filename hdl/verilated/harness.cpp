// C harness around the Verilated `hdl.controller.Controller` (top module "controller"), loaded
// by `hdl.verilated.rtl` with ctypes. Python calls it once per run of ticks, never per cycle:
//
//   snn_new / snn_free        one model instance (its own VerilatedContext)
//   snn_reset                 rst for two cycles, then clock through the INIT sweep
//   snn_run                   n ticks with one frame: per tick the request, the clock until
//                             `done`, the motor command and the cycle count; optionally a
//                             list of addresses through the readback port after the last tick
//   snn_read                  readback of a list of addresses (pipelined, one per cycle)
//
// A cycle is inputs applied (clk low) -> clk 1 -> eval -> clk 0 (inputs change while clk is low,
// sampled at the rising edge). The falling edge is not evaluated: the design has no logic on it,
// and an eval there would only recompute the input-combinational logic with unchanged inputs
// (measured 6 % of the time per cycle); the edge detector's previous clock value is set to 0
// instead, exactly what that eval would leave. Errors are returned as negative codes, never
// thrown.

#include <cstdint>
#include <memory>

#include "Vcontroller.h"
#include "verilated.h"
#include "Vcontroller___024root.h"   // the scheduler's clock-edge state (see cycle())

namespace {

constexpr int RB_LATENCY = 2;   // hdl.controller.RB_LATENCY, checked by the Python side

struct Harness {
    std::unique_ptr<VerilatedContext> ctx;
    std::unique_ptr<Vcontroller> top;
    uint64_t cycles = 0;        // rising edges since construction

    Harness() : ctx(new VerilatedContext), top(new Vcontroller(ctx.get(), "controller")) {
        top->clk = 0;
        top->rst = 0;
        top->tick = 0;
        top->rb_addr = 0;
        top->eval();
    }

    // One rising edge. The falling edge is not evaluated (no logic on it): the edge detector is
    // told the clock went low, as the eval of the falling edge would tell it. If a Verilator
    // release renames this member, the harness stops compiling rather than miscounting edges.
    void cycle() {
        top->clk = 1;
        top->eval();
        top->clk = 0;
        top->rootp->__Vtrigprevexpr___TOP__clk__0 = 0;
        ++cycles;
    }
};

}  // namespace

extern "C" {

void* snn_new() { return new Harness(); }

void snn_free(void* h) { delete static_cast<Harness*>(h); }

uint64_t snn_cycles(void* h) { return static_cast<Harness*>(h)->cycles; }

// Reset; returns the number of cycles `busy` stayed high after the core left reset (the INIT
// sweep), or -1 if it did not end within max_cycles.
int64_t snn_reset(void* hp, int64_t max_cycles) {
    auto* h = static_cast<Harness*>(hp);
    auto* t = h->top.get();
    t->tick = 0;
    t->rst = 1;
    h->cycle();
    h->cycle();
    t->rst = 0;
    // rst is registered once (rst_q) before it resets the core: busy rises one cycle later
    int64_t n = 0, waited = 0;
    while (!t->busy) {
        h->cycle();
        if (++waited > 4) return -1;
    }
    while (t->busy) {
        h->cycle();
        if (++n > max_cycles) return -1;
    }
    return n;
}

// Pipelined readback of n addresses into out (the DUT must be idle).
void snn_read(void* hp, const uint32_t* addrs, int64_t n, uint64_t* out) {
    auto* h = static_cast<Harness*>(hp);
    auto* t = h->top.get();
    for (int64_t i = 0; i < n + RB_LATENCY; ++i) {
        if (i < n) t->rb_addr = addrs[i];
        h->cycle();
        if (i >= RB_LATENCY - 1 && i - (RB_LATENCY - 1) < n) out[i - (RB_LATENCY - 1)] = t->rb_data;
    }
}

// n ticks with the frame (d_left, d_front, d_right mm, sonar, follow, vetoed: held high for the
// first tick only, as a host raises it). Per tick k: motor[k],
// cycles[k] (request cycle to the `done` cycle, both counted); then, if ep_addrs is not null,
// the n_ep readback addresses ep_addrs read after the last tick into ep[i].
// Returns 0, -1 if `done` did not come within max_cycles, -2 if `overrun` is set.
int64_t snn_run(void* hp, int32_t d_left, int32_t d_front, int32_t d_right, int32_t sonar,
                int32_t follow, int32_t vetoed, int64_t n, uint8_t* motor, uint32_t* cycles,
                const uint32_t* ep_addrs, int64_t n_ep, uint64_t* ep, int64_t max_cycles) {
    auto* h = static_cast<Harness*>(hp);
    auto* t = h->top.get();
    t->d_left = d_left;
    t->d_front = d_front;
    t->d_right = d_right;
    t->closest_sonar = sonar;
    t->follow = follow;
    for (int64_t k = 0; k < n; ++k) {
        t->vetoed = k == 0 ? vetoed : 0;
        t->tick = 1;
        h->cycle();               // the request cycle
        t->tick = 0;
        uint32_t c = 1;
        while (!t->done) {
            h->cycle();
            if (++c > max_cycles) return -1;
        }
        motor[k] = t->motor;
        cycles[k] = c;
        if (t->overrun) return -2;
    }
    if (ep_addrs) snn_read(hp, ep_addrs, n_ep, ep);
    return 0;
}

}  // extern "C"
