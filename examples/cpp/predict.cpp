// A C++17 host of the C library through the wrapper include/gtab.hpp: the paper's
// Re_lambda = 64, D = 20 d_p aggregate with A = 8e-19 J, a parcel marched through the same
// conditions, an input error as an exception, and a serial batch.
// Build: c++ -std=c++17 -I include examples/cpp/predict.cpp target/release/libgtab.a -lpthread -ldl -lm -o predict
//    or: c++ -std=c++17 examples/cpp/predict.cpp $(pkg-config --cflags --libs gtab) -o predict
#include <cstdio>
#include <vector>

#include "gtab.hpp"

int main() {
    gtab::Case c{};
    c.particle_diameter = 20e-6;
    c.particle_density = 2650.0;
    c.hamaker = 8e-19;
    c.restitution = 0.9;
    c.aggregate_diameter = 400e-6;
    c.solid_fraction = 0.6;
    c.particles = 5484.0;
    c.fluid_density = 1.2;
    c.kinematic_viscosity = 1.5e-5;
    c.turbulence_kind = GTAB_TURBULENCE_RE_LAMBDA_ETA;
    c.turbulence_a = 64.0;
    c.turbulence_b = 20e-6 / 0.80;

    const gtab::Coefficients coef;
    const gtab::Prediction p = gtab::predict(c, coef);
    std::printf("gtab %s\n", gtab::version().c_str());
    std::printf("regime %d\n", p.regime);
    std::printf("t_br %.17g\n", p.t_br);
    std::printf("ad_eta %.17g\n", p.ad_eta);

    // March a parcel with a host step of t_br/7: it must break at t_br.
    gtab::Parcel parcel(c);
    for (int i = 0; i < 100 && !parcel.broken(); i++) parcel.advance(c, p.t_br / 7.0, coef);
    std::printf("parcel_breakup_age %.17g\n", parcel.state().breakup_age);

    // Errors are exceptions carrying the status and the message naming the field.
    gtab::Case bad = c;
    bad.particle_diameter = -1.0;
    try {
        gtab::predict(bad);
        return 1;
    } catch (const gtab::Error& e) {
        std::printf("bad_input %d %s\n", e.code(), e.what());
    }

    std::vector<gtab::Case> cells{c, c, c};
    cells[1].turbulence_a = 43.0;
    cells[2].hamaker = 1e-21;
    std::vector<gtab::Prediction> out;
    {
        const gtab::ThreadLimit serial(1);  // as under MPI with one rank per core
        out = gtab::predict_batch(cells, coef);
        std::printf("threads %d\n", gtab_threads());
    }
    std::printf("batch_regimes %d %d %d\n", out[0].regime, out[1].regime, out[2].regime);
    return 0;
}
