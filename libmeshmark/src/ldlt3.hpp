// Solves with an Eigen SimplicialLDLT factor on three right-hand sides at once,
// stored interleaved (x0 y0 z0 x1 ...). Internal to libmeshmark.
//
// The factor (P A P^T = L D L^T, L strictly lower in compressed columns) is
// far larger than the caches; Eigen's own solve streams it once per column of
// the right-hand side. Here each triangular solve is one pass over L for the
// three columns, with the diagonal and both permutations fused into the
// passes. Each entry of the result is computed by the same floating-point
// operations in the same order as in the column-wise algorithm it replaces, so
// the results are identical bit for bit:
//   - Arithmetic::divide: what curvature.cpp's solve did (y_j / d_j, every
//     entry subtracted);
//   - Arithmetic::eigen: what Eigen 3.4's SimplicialLDLT::solve does (y_j
//     times the rounded 1 / d_j; in the forward substitution a column j whose
//     value is exactly zero is skipped, which can only change the sign of a
//     zero). About 2.5 times faster than Eigen's solve on three columns.
// (A row-oriented forward substitution through a compressed-row copy of L was
// measured no faster inside the library, for 12 bytes per entry more.)
#pragma once

#include <cmath>
#include <cstddef>
#include <vector>

#include <Eigen/SparseCholesky>

namespace meshmark {
namespace detail {

class Ldlt3 {
public:
    using Factor = Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>>;
    enum class Arithmetic { divide, eigen };

    // Storage of L's values: the factor's own doubles, or a copy for a
    // preconditioner only, where the approximation changes the iterates but
    // not the tolerance they reach: the values rounded to float (half the
    // bytes to stream) and the entries below kDropped in magnitude left out.
    // L of the curvature filter (M + t L_cot) is unit lower triangular and
    // its fill decays away from the diagonal: at 1e-3, 45 % of the entries of
    // euclid/dragon.ply's factor stay (520 510 of 1 147 833), and the embedder's
    // CG took the same number of iterations as with all of them on five corpus
    // models (dragon 81, nefertiti 27, horse.ply 40, beast 49, rocker-arm 39;
    // at 1e-2, 30 % stay and dragon takes 87). Dropping keeps L D L^T
    // symmetric positive definite (D > 0), so CG stays well defined.
    enum class Values { exact, preconditioner };
    static constexpr double kDropped = 1e-3;

    Ldlt3() = default;
    // `chol` must outlive this object and stay unchanged (its L is read in place).
    Ldlt3(const Factor& chol, Arithmetic arith, Values values = Values::exact) { init(chol, arith, values); }
    void init(const Factor& chol, Arithmetic arith, Values values = Values::exact) {
        arith_ = arith;
        const auto& L = chol.matrixL().nestedExpression();
        n_ = static_cast<std::size_t>(L.cols());
        Cp_ = L.outerIndexPtr();
        Ci_ = L.innerIndexPtr();
        Cx_ = L.valuePtr();
        fx_.clear();
        own_p_.clear();
        own_i_.clear();
        if (values == Values::preconditioner) {
            own_p_.assign(n_ + 1, 0);
            for (std::size_t j = 0; j < n_; ++j) {
                for (int q = Cp_[j]; q < Cp_[j + 1]; ++q)
                    if (std::fabs(Cx_[q]) >= kDropped) {
                        own_i_.push_back(Ci_[q]);
                        fx_.push_back(static_cast<float>(Cx_[q]));
                    }
                own_p_[j + 1] = static_cast<int>(own_i_.size());
            }
            Cp_ = own_p_.data();
            Ci_ = own_i_.data();
            Cx_ = nullptr;  // the exact values are not this object's any more
        }
        const auto& D = chol.vectorD();
        d_.resize(n_);
        inv_d_.resize(n_);
        for (std::size_t j = 0; j < n_; ++j) {
            d_[j] = D[static_cast<Eigen::Index>(j)];
            inv_d_[j] = 1.0 / d_[j];  // Eigen: m_diag.asDiagonal().inverse() * dest
        }
        // Eigen: dest = P b (dest[P[i]] = b[i]); result = Pinv dest (out[Pinv[i]] = dest[i]).
        // Row j of the permuted system reads b[src_[j]] and writes out[dst_[j]].
        src_.assign(n_, 0);
        dst_.assign(n_, 0);
        const auto& P = chol.permutationP().indices();
        const auto& Pinv = chol.permutationPinv().indices();
        const bool permuted = P.size() > 0;
        for (std::size_t i = 0; i < n_; ++i) {
            if (permuted) {
                src_[static_cast<std::size_t>(P[static_cast<Eigen::Index>(i)])] = static_cast<int>(i);
                dst_[i] = Pinv[static_cast<Eigen::Index>(i)];
            } else {
                src_[i] = static_cast<int>(i);
                dst_[i] = static_cast<int>(i);
            }
        }
        y_.assign(3 * n_, 0.0);
    }

    std::size_t size() const { return n_; }

    // z = A^-1 r on three interleaved columns (z may alias r). Not reentrant:
    // it uses a work buffer of this object.
    void solve(const double* r, double* z) const {
        if (!fx_.empty()) solve_with(fx_.data(), r, z);
        else solve_with(Cx_, r, z);
    }

    // z = A^-1 r on w interleaved columns (row i of r at r[w i ... w i + w - 1];
    // z may alias r): one pass over L for all of them. Each column gets the
    // operations, in the order, of the three-column solve (and so of Eigen's
    // column-wise solve), so the results are the same bit for bit; only the
    // factor is streamed w / 3 times less. Exact values only.
    void solve_columns(const double* r, double* z, std::size_t w) const {
        std::vector<double>& y = yw_;
        y.resize(w * n_);
        const bool eigen = arith_ == Arithmetic::eigen;
        for (std::size_t j = 0; j < n_; ++j) {
            const double* rj = r + w * static_cast<std::size_t>(src_[j]);
            for (std::size_t c = 0; c < w; ++c) y[w * j + c] = rj[c];
        }
        std::vector<double> yj(w);
        std::vector<std::size_t> live(w);
        for (std::size_t j = 0; j < n_; ++j) {
            std::size_t nl = 0;
            for (std::size_t c = 0; c < w; ++c) {
                yj[c] = y[w * j + c];
                if (!eigen || yj[c] != 0) live[nl++] = c;  // Eigen skips a column whose value is zero
            }
            if (nl == 0) continue;
            const int end = Cp_[j + 1];
            if (nl == w) {
                for (int p = Cp_[j]; p < end; ++p) {
                    double* yi = y.data() + w * static_cast<std::size_t>(Ci_[p]);
                    const double l = Cx_[p];
                    for (std::size_t c = 0; c < w; ++c) yi[c] -= l * yj[c];
                }
            } else {
                for (int p = Cp_[j]; p < end; ++p) {
                    double* yi = y.data() + w * static_cast<std::size_t>(Ci_[p]);
                    const double l = Cx_[p];
                    for (std::size_t q = 0; q < nl; ++q) yi[live[q]] -= l * yj[live[q]];
                }
            }
        }
        for (std::size_t j = n_; j-- > 0;) {
            double* yr = y.data() + w * j;
            for (std::size_t c = 0; c < w; ++c) yj[c] = eigen ? inv_d_[j] * yr[c] : yr[c] / d_[j];
            for (int p = Cp_[j]; p < Cp_[j + 1]; ++p) {
                const double* yi = y.data() + w * static_cast<std::size_t>(Ci_[p]);
                const double l = Cx_[p];
                for (std::size_t c = 0; c < w; ++c) yj[c] -= l * yi[c];
            }
            for (std::size_t c = 0; c < w; ++c) yr[c] = yj[c];
        }
        for (std::size_t i = 0; i < n_; ++i) {
            double* zi = z + w * static_cast<std::size_t>(dst_[i]);
            for (std::size_t c = 0; c < w; ++c) zi[c] = y[w * i + c];
        }
    }

private:
    template <class Value>
    void solve_with(const Value* Cx, const double* r, double* z) const {
        double* y = y_.data();
        const bool eigen = arith_ == Arithmetic::eigen;
        // y = P r; L y = y column by column.
        for (std::size_t j = 0; j < n_; ++j) {
            const double* rj = r + 3 * static_cast<std::size_t>(src_[j]);
            y[3 * j] = rj[0];
            y[3 * j + 1] = rj[1];
            y[3 * j + 2] = rj[2];
        }
        for (std::size_t j = 0; j < n_; ++j) {
            const double y0 = y[3 * j], y1 = y[3 * j + 1], y2 = y[3 * j + 2];
            const int end = Cp_[j + 1];
            if (!eigen || (y0 != 0 && y1 != 0 && y2 != 0)) {
                for (int p = Cp_[j]; p < end; ++p) {
                    double* yi = y + 3 * static_cast<std::size_t>(Ci_[p]);
                    const double l = static_cast<double>(Cx[p]);
                    yi[0] -= l * y0;
                    yi[1] -= l * y1;
                    yi[2] -= l * y2;
                }
            } else if (y0 != 0 || y1 != 0 || y2 != 0) {  // Eigen skips a column whose value is zero
                for (int p = Cp_[j]; p < end; ++p) {
                    double* yi = y + 3 * static_cast<std::size_t>(Ci_[p]);
                    const double l = static_cast<double>(Cx[p]);
                    if (y0 != 0) yi[0] -= l * y0;
                    if (y1 != 0) yi[1] -= l * y1;
                    if (y2 != 0) yi[2] -= l * y2;
                }
            }
        }
        // D, then L^T y = y column by column, then the inverse permutation.
        for (std::size_t j = n_; j-- > 0;) {
            double y0, y1, y2;
            if (eigen) {
                const double s = inv_d_[j];
                y0 = s * y[3 * j];
                y1 = s * y[3 * j + 1];
                y2 = s * y[3 * j + 2];
            } else {
                const double d = d_[j];
                y0 = y[3 * j] / d;
                y1 = y[3 * j + 1] / d;
                y2 = y[3 * j + 2] / d;
            }
            for (int p = Cp_[j]; p < Cp_[j + 1]; ++p) {
                const double* yi = y + 3 * static_cast<std::size_t>(Ci_[p]);
                y0 -= static_cast<double>(Cx[p]) * yi[0];
                y1 -= static_cast<double>(Cx[p]) * yi[1];
                y2 -= static_cast<double>(Cx[p]) * yi[2];
            }
            y[3 * j] = y0;
            y[3 * j + 1] = y1;
            y[3 * j + 2] = y2;
        }
        for (std::size_t i = 0; i < n_; ++i) {
            double* zi = z + 3 * static_cast<std::size_t>(dst_[i]);
            zi[0] = y[3 * i];
            zi[1] = y[3 * i + 1];
            zi[2] = y[3 * i + 2];
        }
    }

    Arithmetic arith_ = Arithmetic::divide;
    std::size_t n_ = 0;
    const int *Cp_ = nullptr, *Ci_ = nullptr;
    const double* Cx_ = nullptr;
    std::vector<double> d_, inv_d_;
    std::vector<int> src_, dst_;
    std::vector<float> fx_;
    std::vector<int> own_p_, own_i_;  // L's pattern without the dropped entries (Values::preconditioner)
    mutable std::vector<double> y_;
    mutable std::vector<double> yw_;  // solve_columns' work buffer
};

}  // namespace detail
}  // namespace meshmark
