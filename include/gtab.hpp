/* gtab.hpp: a small C++17 wrapper over the C library gtab.h (the G-TAB model of Yao &
 * Capecelatro, JFM 911 A10, 2021). SI units throughout. Header-only; link libgtab as for C.
 *
 *   gtab::Case c = ...;                       // the plain C struct GtabCase
 *   gtab::Prediction p = gtab::predict(c);    // throws gtab::Error on bad input
 *   gtab::ThreadLimit serial(1);              // batch calls serial while `serial` lives
 *   gtab::Parcel parcel(c);                   // a parcel's state, advanced with parcel.advance
 */
#ifndef GTAB_HPP
#define GTAB_HPP

#include <stdexcept>
#include <string>
#include <vector>

#include "gtab.h"

namespace gtab {

using Case = GtabCase;
using Prediction = GtabPrediction;
using ParcelStep = GtabParcelStep;

/* A failed call: the status code and the library's message for it (field, value, range). */
class Error : public std::runtime_error {
public:
    Error(int code, const std::string& what) : std::runtime_error(what), code_(code) {}
    int code() const noexcept { return code_; }

private:
    int code_;
};

/* Throws gtab::Error for a non-zero status, with the last error of this thread. */
inline void check(int status, const char* function) {
    if (status == GTAB_OK) return;
    char msg[1024] = {0};
    gtab_last_error(msg, sizeof msg);
    throw Error(status, std::string(function) + ": " + gtab_error_message(status) + ": " + msg);
}

inline std::string version() { return gtab_version(); }

/* The model coefficients: the paper's defaults, or read from a TOML file. */
class Coefficients {
public:
    Coefficients() { check(gtab_coefficients_default(&c_), "gtab_coefficients_default"); }
    static Coefficients load(const std::string& path) {
        Coefficients c;
        check(gtab_coefficients_load(path.c_str(), &c.c_), "gtab_coefficients_load");
        return c;
    }
    const GtabCoefficients* get() const noexcept { return &c_; }
    GtabCoefficients& raw() noexcept { return c_; }

private:
    GtabCoefficients c_{};
};

inline Prediction predict(const Case& c, const Coefficients& coef = Coefficients()) {
    Prediction p{};
    check(gtab_predict(&c, coef.get(), &p), "gtab_predict");
    return p;
}

/* One prediction per case; throws for the first failing case (its index is in the message). */
inline std::vector<Prediction> predict_batch(const std::vector<Case>& cases,
                                             const Coefficients& coef = Coefficients()) {
    std::vector<Prediction> out(cases.size());
    check(gtab_predict_batch(cases.data(), cases.size(), coef.get(), out.data(), nullptr),
          "gtab_predict_batch");
    return out;
}

/* RAII: sets the batch call's thread count (1 = serial, n > 1 a pool of n) and restores the
 * default (0: RAYON_NUM_THREADS, else one per core) when destroyed. The setting is global to
 * the library, not per thread. */
class ThreadLimit {
public:
    explicit ThreadLimit(int n) {
        check(gtab_set_threads(n), "gtab_set_threads");
    }
    ~ThreadLimit() { gtab_set_threads(0); }
    ThreadLimit(const ThreadLimit&) = delete;
    ThreadLimit& operator=(const ThreadLimit&) = delete;
};

/* A parcel's G-TAB state, as a host keeps it between steps. */
class Parcel {
public:
    explicit Parcel(const Case& released) { check(gtab_parcel_init(&released, &s_), "gtab_parcel_init"); }
    explicit Parcel(const GtabParcel& stored) noexcept : s_(stored) {}
    /* Advances the state by dt (s) in the local conditions `local`. */
    ParcelStep advance(const Case& local, double dt, const Coefficients& coef = Coefficients()) {
        ParcelStep step{};
        check(gtab_parcel_advance(&s_, &local, coef.get(), dt, &step), "gtab_parcel_advance");
        return step;
    }
    bool broken() const noexcept { return s_.broken != 0; }
    const GtabParcel& state() const noexcept { return s_; }

private:
    GtabParcel s_{};
};

}  // namespace gtab

#endif /* GTAB_HPP */
