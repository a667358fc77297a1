// SPDX-License-Identifier: Apache-2.0
#include "core/oximetry/oximetry.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <optional>

#include "core/spectral/reflectance.h"

namespace mvhsi::oximetry {

std::string_view methodName(Method method) { return method == Method::WideGap ? "wide-gap" : "unmix"; }

StatusOr<Method> parseMethod(std::string_view name) {
  if (name == "wide-gap" || name == "widegap" || name == "second-derivative") return Method::WideGap;
  if (name == "unmix" || name == "unmixing" || name == "mbll") return Method::Unmix;
  return absl::InvalidArgumentError(
      fmt::format("oximetry: unknown method '{}' (use wide-gap or unmix)", std::string(name)));
}

namespace {

constexpr double kClipMin = 1e-4, kClipMax = 2.0;
constexpr double kBaselineCentreNm = 560.0;

// Second-difference stencil rows (i−, i, i+) over wavelength-sorted bands, for non-uniform gaps:
// d2A_i = 2[A_{i−}/(h1(h1+h2)) − A_i/(h1·h2) + A_{i+}/(h2(h1+h2))], exact for a + bλ (→ 0) and cλ² (→ 2c).
struct Stencil {
  int lo, mid, hi;
};

std::vector<Stencil> stencils(const std::vector<double>& wl_sorted, double gap_nm) {
  const int n = static_cast<int>(wl_sorted.size());
  std::vector<Stencil> out;
  if (gap_nm <= 0.0) {
    for (int i = 1; i + 1 < n; ++i) out.push_back({i - 1, i, i + 1});
    return out;
  }
  for (int i = 0; i < n; ++i) {
    int best_lo = -1, best_hi = -1;
    double dlo = gap_nm / 2.0, dhi = gap_nm / 2.0;
    for (int j = 0; j < n; ++j) {
      if (j < i && std::abs(wl_sorted[i] - wl_sorted[j] - gap_nm) <= dlo) {
        dlo = std::abs(wl_sorted[i] - wl_sorted[j] - gap_nm);
        best_lo = j;
      }
      if (j > i && std::abs(wl_sorted[j] - wl_sorted[i] - gap_nm) <= dhi) {
        dhi = std::abs(wl_sorted[j] - wl_sorted[i] - gap_nm);
        best_hi = j;
      }
    }
    if (best_lo >= 0 && best_hi >= 0) out.push_back({best_lo, i, best_hi});
  }
  return out;
}

// Orthonormal basis (columns) of the orthogonal complement of the columns of B (n×p, full column rank).
Eigen::MatrixXd complementBasis(const Eigen::MatrixXd& B) {
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(B);
  const Eigen::MatrixXd Q = qr.householderQ() * Eigen::MatrixXd::Identity(B.rows(), B.rows());
  return Q.rightCols(B.rows() - B.cols());
}

// Second-difference rows over the wavelength-sorted bands (`order`), whitened when options.gls.
StatusOr<Eigen::MatrixXd> wideGapTransform(const std::vector<double>& wavelengths_nm,
                                           const std::vector<int>& order, const ModelOptions& options) {
  const int n = static_cast<int>(wavelengths_nm.size());
  std::vector<double> wl_sorted;
  for (int i : order) wl_sorted.push_back(wavelengths_nm[i]);
  const auto rows = stencils(wl_sorted, options.gap_nm);
  if (rows.empty()) {
    return absl::InvalidArgumentError(fmt::format(
        "oximetry: no band has partners {} nm below and above it; choose a smaller gap", options.gap_nm));
  }
  Eigen::MatrixXd D = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(rows.size()), n);
  for (size_t r = 0; r < rows.size(); ++r) {
    const int a = order[rows[r].lo], b = order[rows[r].mid], c = order[rows[r].hi];
    const double h1 = wavelengths_nm[b] - wavelengths_nm[a], h2 = wavelengths_nm[c] - wavelengths_nm[b];
    D(static_cast<Eigen::Index>(r), a) = 2.0 / (h1 * (h1 + h2));
    D(static_cast<Eigen::Index>(r), b) = -2.0 / (h1 * h2);
    D(static_cast<Eigen::Index>(r), c) = 2.0 / (h2 * (h1 + h2));
  }
  if (!options.gls) return D;
  // (D·Dᵀ)^(−1/2)·D: whitens the correlated second differences. Rank-deficient stacks (gap stencils with more
  // rows than n − 2) are reduced to an orthonormal basis of D's row space.
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(D * D.transpose());
  const double tol = es.eigenvalues().maxCoeff() * 1e-12;
  std::vector<Eigen::Index> keep;
  for (Eigen::Index i = 0; i < es.eigenvalues().size(); ++i) {
    if (es.eigenvalues()(i) > tol) keep.push_back(i);
  }
  Eigen::MatrixXd W(static_cast<Eigen::Index>(keep.size()), D.rows());
  for (size_t i = 0; i < keep.size(); ++i) {
    W.row(static_cast<Eigen::Index>(i)) =
        es.eigenvectors().col(keep[i]).transpose() / std::sqrt(es.eigenvalues()(keep[i]));
  }
  return Eigen::MatrixXd(W * D);
}

// The orthogonal complement of the baseline (1, λ − 560 nm and, with melanin, its power law).
Eigen::MatrixXd unmixTransform(const std::vector<double>& wavelengths_nm, bool melanin) {
  const int n = static_cast<int>(wavelengths_nm.size());
  const int p = melanin ? 3 : 2;
  Eigen::MatrixXd B(n, p);
  for (int k = 0; k < n; ++k) {
    B(k, 0) = 1.0;
    B(k, 1) = wavelengths_nm[k] - kBaselineCentreNm;
    if (melanin) B(k, 2) = std::pow(wavelengths_nm[k] / kBaselineCentreNm, -3.46);
  }
  return complementBasis(B).transpose();
}

OximetryModel::Kernel kernelOf(const Eigen::MatrixXd& T, const Eigen::MatrixXd& M, const Eigen::MatrixXd& P,
                               const Eigen::Matrix2d& MtM, double min_thb) {
  OximetryModel::Kernel k;
  k.n = static_cast<int>(T.cols());
  k.m = static_cast<int>(T.rows());
  const double to_log2 = -std::log10(2.0);  // A = −log10 R = −log10(2)·log2 R
  for (int r = 0; r < k.m; ++r) {
    for (int c = 0; c < k.n; ++c) k.t_log2.push_back(static_cast<float>(T(r, c) * to_log2));
    k.p1.push_back(static_cast<float>(P(0, r)));
    k.p2.push_back(static_cast<float>(P(1, r)));
    k.m1.push_back(static_cast<float>(M(r, 0)));
    k.m2.push_back(static_cast<float>(M(r, 1)));
  }
  k.inv_m1_sq = static_cast<float>(1.0 / MtM(0, 0));
  k.inv_m2_sq = static_cast<float>(1.0 / MtM(1, 1));
  k.min_thb = static_cast<float>(min_thb);
  return k;
}

// Automatic stencil: neighbouring bands or a gap of 12–40 nm, whichever propagates reflectance noise into
// StO2 least (the SD ratio between stencils does not depend on SNR or cL). Ties keep the earlier candidate.
StatusOr<OximetryModel> bestGapModel(const std::vector<double>& wavelengths_nm,
                                     const std::vector<double>& fwhm_nm,
                                     const spectral::ExtinctionTable& table, const ModelOptions& options) {
  std::optional<OximetryModel> best;
  double best_sd = HUGE_VAL;
  Status first_error = OkStatus();
  std::vector<double> gaps = {0.0};
  for (double g = 12.0; g <= 40.0; g += 2.0) gaps.push_back(g);
  for (double g : gaps) {
    ModelOptions o = options;
    o.gap_nm = g;
    auto m = OximetryModel::create(wavelengths_nm, fwhm_nm, table, o);
    if (!m.ok()) {
      if (first_error.ok()) first_error = m.status();
      continue;
    }
    const double sd = m->predictedSto2Sd(0.5, 1e-5, 100.0);
    if (sd < best_sd * (1.0 - 1e-9)) {
      best_sd = sd;
      best = std::move(m).value();
    }
  }
  if (!best) return first_error;
  return std::move(*best);
}

// Enough distinct bands for the method; their indices in wavelength order.
StatusOr<std::vector<int>> sortedBands(const std::vector<double>& wavelengths_nm,
                                       const std::vector<double>& fwhm_nm, const ModelOptions& options) {
  const int n = static_cast<int>(wavelengths_nm.size());
  const int min_bands = options.method == Method::Unmix && options.melanin ? 6 : 5;
  if (n < min_bands) {
    return absl::InvalidArgumentError(
        fmt::format("oximetry: {} bands given, {} needs at least {} (two haemoglobins plus the baseline{} "
                    "and ≥ 1 degree of freedom for the residual)",
                    n, methodName(options.method), min_bands, options.melanin ? " and melanin" : ""));
  }
  if (!fwhm_nm.empty() && static_cast<int>(fwhm_nm.size()) != n) {
    return absl::InvalidArgumentError(
        fmt::format("oximetry: {} FWHM values for {} wavelengths", fwhm_nm.size(), n));
  }
  std::vector<int> order(static_cast<size_t>(n));
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) { return wavelengths_nm[a] < wavelengths_nm[b]; });
  for (int i = 0; i + 1 < n; ++i) {
    if (!(wavelengths_nm[order[i + 1]] - wavelengths_nm[order[i]] > 0.5)) {
      return absl::InvalidArgumentError(fmt::format("oximetry: bands at {} and {} nm are duplicates",
                                                    wavelengths_nm[order[i]], wavelengths_nm[order[i + 1]]));
    }
  }
  return order;
}

}  // namespace

StatusOr<OximetryModel> OximetryModel::create(const std::vector<double>& wavelengths_nm,
                                              const std::vector<double>& fwhm_nm,
                                              const spectral::ExtinctionTable& table,
                                              const ModelOptions& options) {
  if (options.method == Method::WideGap && options.gap_nm < 0.0)
    return bestGapModel(wavelengths_nm, fwhm_nm, table, options);
  MVHSI_ASSIGN_OR_RETURN(const std::vector<int> order, sortedBands(wavelengths_nm, fwhm_nm, options));
  const int n = static_cast<int>(wavelengths_nm.size());
  OximetryModel model;
  model.options_ = options;
  model.wavelength_nm_ = wavelengths_nm;
  model.fwhm_nm_.resize(static_cast<size_t>(n));
  model.cube_bands_.resize(static_cast<size_t>(n));
  std::iota(model.cube_bands_.begin(), model.cube_bands_.end(), 0);

  model.E_.resize(n, 2);
  for (int k = 0; k < n; ++k) {
    const double wl = wavelengths_nm[k];
    double fwhm = fwhm_nm.empty() ? 0.0 : fwhm_nm[k];
    if (!(fwhm > 0.0)) fwhm = options.default_fwhm_nm;
    if (!options.band_average) fwhm = 0.0;
    model.fwhm_nm_[k] = fwhm;
    const double reach = 3.0 * fwhm;
    if (!(wl - reach >= table.minNm() && wl + reach <= table.maxNm())) {
      return absl::OutOfRangeError(
          fmt::format("oximetry: band {} nm (FWHM {} nm) lies outside the extinction table ({}–{} nm)", wl,
                      fwhm, table.minNm(), table.maxNm()));
    }
    const auto e = fwhm > 0.0 ? table.gaussianBandAverage(wl, fwhm)
                              : spectral::ExtinctionTable::Pair{table.hbo2(wl), table.hb(wl)};
    model.E_(k, 0) = e.hbo2;
    model.E_(k, 1) = e.hb;
  }

  if (options.method == Method::WideGap) {
    MVHSI_ASSIGN_OR_RETURN(model.T_, wideGapTransform(wavelengths_nm, order, options));
  } else {
    model.T_ = unmixTransform(wavelengths_nm, options.melanin);
  }

  model.M_ = model.T_ * model.E_;
  const Eigen::Matrix2d MtM = model.M_.transpose() * model.M_;
  // Separability: the two projected ε columns must not be (nearly) parallel.
  const double cos_angle = std::abs(MtM(0, 1)) / std::sqrt(MtM(0, 0) * MtM(1, 1));
  if (!(MtM(0, 0) > 0.0 && MtM(1, 1) > 0.0) || !(cos_angle < 0.9999)) {
    std::string list;
    for (double w : wavelengths_nm) list += fmt::format("{}{}", list.empty() ? "" : ", ", w);
    return absl::InvalidArgumentError(
        fmt::format("oximetry: bands {} nm cannot separate HbO2 from Hb once the baseline is removed (|cos| "
                    "= {:.6f}); use bands across the Q-band peaks, e.g. 520, 540, 560, 576, 600 nm",
                    list, cos_angle));
  }
  model.P_ = MtM.inverse() * model.M_.transpose();
  model.kernel_ = kernelOf(model.T_, model.M_, model.P_, MtM, options.min_thb_m_cm);
  return model;
}

StatusOr<OximetryModel> OximetryModel::forCube(const spectral::SpectralCube& cube,
                                               const spectral::ExtinctionTable& table,
                                               const ModelOptions& options, const BandSelection& selection) {
  std::vector<double> wl, fw;
  std::vector<int> idx;
  for (int b = 0; b < cube.bandCount(); ++b) {
    const double w = cube.band(b).wavelength_nm;
    if (w >= selection.min_nm && w <= selection.max_nm) {
      wl.push_back(w);
      fw.push_back(cube.band(b).fwhm_nm);
      idx.push_back(b);
    }
  }
  const size_t need = options.method == Method::Unmix && options.melanin ? 6 : 5;
  if (wl.size() < need) {
    std::string all;
    for (int b = 0; b < cube.bandCount(); ++b) {
      all += fmt::format("{}{:g}", all.empty() ? "" : ", ", cube.band(b).wavelength_nm);
    }
    return absl::InvalidArgumentError(fmt::format(
        "{}: {} of the cube's bands lie in the fit range {:g}–{:g} nm, oximetry needs ≥ {} (cube bands: {} "
        "nm{}); "
        "widen the range (--range) if the cube is sampled elsewhere",
        cube.provenance().source.empty() ? "oximetry" : cube.provenance().source, wl.size(), selection.min_nm,
        selection.max_nm, need, all.empty() ? "none" : all,
        cube.bandCount() > 0 && cube.band(0).wavelength_nm == 0.0 ? "; the cube carries no wavelengths"
                                                                  : ""));
  }
  auto model = create(wl, fw, table, options);
  if (!model.ok()) return model.status();
  model->cube_bands_ = idx;
  return model;
}

std::string OximetryModel::describe() const {
  std::string bands;
  for (size_t i = 0; i < wavelength_nm_.size(); ++i) {
    bands += fmt::format("{}{:g}", i ? "/" : "", wavelength_nm_[i]);
  }
  std::string fw = fwhm_nm_.empty() ? "?" : fmt::format("{:g}", fwhm_nm_.front());
  std::string stencil;
  if (options_.method == Method::WideGap) {
    stencil = options_.gap_nm > 0.0 ? fmt::format(", gap {:g} nm", options_.gap_nm) : ", neighbouring bands";
  }
  return fmt::format("{}{} on {} nm, FWHM {} nm{}, {} fit rows", methodName(options_.method),
                     options_.method == Method::WideGap && options_.gls ? " (GLS)" : "", bands, fw, stencil,
                     T_.rows());
}

OximetryModel::Fit OximetryModel::solve(const Eigen::VectorXd& y, bool nonnegative) const {
  Fit f;
  Eigen::Vector2d c = P_ * y;
  if (nonnegative && (c(0) < 0.0 || c(1) < 0.0)) {
    // Exact 2-variable NNLS: the optimum lies on one of the two axes; fit each column alone (clipped ≥ 0)
    // and keep the smaller residual.
    const double s1 = M_.col(0).dot(y), s2 = M_.col(1).dot(y);
    const double a1 = std::max(0.0, s1 / M_.col(0).squaredNorm());
    const double a2 = std::max(0.0, s2 / M_.col(1).squaredNorm());
    const double r1 = (y - a1 * M_.col(0)).squaredNorm(), r2 = (y - a2 * M_.col(1)).squaredNorm();
    c = r1 <= r2 ? Eigen::Vector2d(a1, 0.0) : Eigen::Vector2d(0.0, a2);
  }
  f.hbo2 = c(0);
  f.hb = c(1);
  f.thb = c(0) + c(1);
  const double yn = y.norm();
  f.residual = yn > 0.0 ? (y - M_ * c).norm() / yn : std::numeric_limits<double>::quiet_NaN();
  const bool has_blood =
      nonnegative ? f.thb > options_.min_thb_m_cm : std::abs(f.thb) > options_.min_thb_m_cm;
  f.valid = has_blood && std::isfinite(f.thb);
  if (f.valid) f.sto2 = f.hbo2 / f.thb;
  return f;
}

OximetryModel::Fit OximetryModel::fitAbsorbance(const double* absorbance) const {
  const Eigen::Map<const Eigen::VectorXd> A(absorbance, bandCount());
  return solve(T_ * A, true);
}

OximetryModel::Fit OximetryModel::fitUnconstrained(const double* absorbance) const {
  const Eigen::Map<const Eigen::VectorXd> A(absorbance, bandCount());
  return solve(T_ * A, false);
}

OximetryModel::Fit OximetryModel::fitReflectance(const double* reflectance) const {
  Eigen::VectorXd A(bandCount());
  for (int k = 0; k < bandCount(); ++k) {
    const double r = reflectance[k];
    if (!(r > 0.0) || !std::isfinite(r)) return Fit{};
    A(k) = -std::log10(std::clamp(r, kClipMin, kClipMax));
  }
  return solve(T_ * A, true);
}

double OximetryModel::predictedSto2Sd(double sto2, double thb_m_cm, double snr) const {
  // S = c1/(c1+c2), c = P·T·A; ∂S/∂c = (c2, −c1)/(c1+c2)²; white noise δA = 1/(snr·ln10) per band.
  const double c1 = sto2 * thb_m_cm, c2 = (1.0 - sto2) * thb_m_cm;
  const Eigen::Vector2d g(c2 / (thb_m_cm * thb_m_cm), -c1 / (thb_m_cm * thb_m_cm));
  const Eigen::RowVectorXd gK = g.transpose() * P_ * T_;
  return gK.norm() / (snr * std::log(10.0));
}

MapSummary summarizeMaps(const OximetryMaps& maps, const cv::Mat& roi) {
  MapSummary s;
  std::vector<float> values;
  std::vector<float> residuals;
  double sum = 0.0, sum2 = 0.0, thb_sum = 0.0;
  for (int y = 0; y < maps.sto2.rows; ++y) {
    const float* p = maps.sto2.ptr<float>(y);
    const float* t = maps.thb.ptr<float>(y);
    const float* r = maps.residual.empty() ? nullptr : maps.residual.ptr<float>(y);
    const uint8_t* m = roi.empty() ? nullptr : roi.ptr<uint8_t>(y);
    for (int x = 0; x < maps.sto2.cols; ++x) {
      if (m && !m[x]) continue;
      ++s.pixels;
      if (!std::isfinite(p[x])) continue;
      values.push_back(p[x]);
      if (r) residuals.push_back(r[x]);
      sum += p[x];
      sum2 += static_cast<double>(p[x]) * p[x];
      thb_sum += t[x];
    }
  }
  s.valid_pixels = static_cast<long long>(values.size());
  s.valid_fraction = s.pixels > 0 ? static_cast<double>(s.valid_pixels) / static_cast<double>(s.pixels) : 0.0;
  if (values.empty()) return s;
  const double n = static_cast<double>(values.size());
  s.mean_sto2 = sum / n;
  s.sd_sto2 = values.size() > 1 ? std::sqrt(std::max(0.0, (sum2 - sum * sum / n) / (n - 1.0))) : 0.0;
  s.mean_thb = thb_sum / n;
  auto quantile = [](std::vector<float>& v, double q) {
    const size_t i = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size() - 1) + 0.5));
    std::nth_element(v.begin(), v.begin() + static_cast<long>(i), v.end());
    return static_cast<double>(v[i]);
  };
  s.median_sto2 = quantile(values, 0.5);
  s.p05_sto2 = quantile(values, 0.05);
  s.p95_sto2 = quantile(values, 0.95);
  if (!residuals.empty()) s.median_residual = quantile(residuals, 0.5);
  return s;
}

}  // namespace mvhsi::oximetry
