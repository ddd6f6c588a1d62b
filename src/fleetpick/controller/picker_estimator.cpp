#include "fleetpick/controller/picker_estimator.h"

#include <algorithm>
#include <cmath>

namespace fleetpick::controller {

PickerEstimator::PickerEstimator(const SiteModel& site, double speed_mps, Millis mean_line_service)
    : site_(&site), speed_mps_(speed_mps), mean_line_service_(mean_line_service) {}

PickerEstimator::Rec& PickerEstimator::rec(PickerId picker) {
  if (picker.value >= pickers_.size()) {
    Rec unknown;
    unknown.from = static_cast<uint32_t>(site_->induction_site());
    pickers_.resize(picker.value + 1, unknown);
  }
  return pickers_[picker.value];
}

const PickerEstimator::Rec* PickerEstimator::find(PickerId picker) const {
  return picker.value < pickers_.size() ? &pickers_[picker.value] : nullptr;
}

void PickerEstimator::logged_in(PickerId picker, std::optional<SiteId> at) {
  Rec& r = rec(picker);
  r = Rec{};
  r.from = at ? at->value : static_cast<uint32_t>(site_->induction_site());
}

void PickerEstimator::seen(PickerId picker, SiteId at) {
  Rec& r = rec(picker);
  r.from = at.value;
  r.target.reset();
}

void PickerEstimator::sent(PickerId picker, SiteId target, Millis now) {
  Rec& r = rec(picker);
  r.target = target.value;
  r.sent_at = now;
  r.picking_since.reset();
}

void PickerEstimator::arrived(PickerId picker) {
  Rec& r = rec(picker);
  if (r.target) r.from = *r.target;
  r.target.reset();
}

void PickerEstimator::picking_started(PickerId picker, int lines, Millis now) {
  arrived(picker);
  Rec& r = rec(picker);
  r.picking_since = now;
  r.lines = lines;
}

void PickerEstimator::stop_served(PickerId picker) { rec(picker).picking_since.reset(); }

double PickerEstimator::walked(const Rec& r, Millis now) const {
  const double total = site_->distance(r.from, *r.target);
  const double metres =
      static_cast<double>(std::max<int64_t>(0, (now - r.sent_at).count())) / 1000.0 * speed_mps_;
  return std::min(total, metres);
}

Point2 PickerEstimator::position(PickerId picker, Millis now) const {
  const Rec* r = find(picker);
  if (!r) return site_->point(site_->induction_site());
  if (!r->target) return site_->point(r->from);
  const double total = site_->distance(r->from, *r->target);
  const Point2 a = site_->point(r->from), b = site_->point(*r->target);
  if (total <= 0) return b;
  const double f = walked(*r, now) / total;
  return Point2{a.x + (b.x - a.x) * f, a.y + (b.y - a.y) * f};
}

double PickerEstimator::distance_to(PickerId picker, SiteId site, Millis now) const {
  const Rec* r = find(picker);
  if (!r) return site_->distance(site_->induction_site(), site.value);
  if (!r->target) return site_->distance(r->from, site.value);
  // Back through where it set off, or on through its target.
  const double total = site_->distance(r->from, *r->target);
  const double w = walked(*r, now);
  return std::min(w + site_->distance(r->from, site.value),
                  (total - w) + site_->distance(*r->target, site.value));
}

Millis PickerEstimator::time_to_arrival(PickerId picker, Millis now) const {
  const Rec* r = find(picker);
  if (!r || !r->target) return Millis{0};
  const double remaining = site_->distance(r->from, *r->target) - walked(*r, now);
  return Millis{static_cast<int64_t>(std::ceil(remaining / speed_mps_ * 1000.0 - 1e-9))};
}

Millis PickerEstimator::service_remaining(PickerId picker, Millis now) const {
  const Rec* r = find(picker);
  if (!r || !r->picking_since) return Millis{0};
  const Millis total{mean_line_service_.count() * std::max(1, r->lines)};
  return std::max(Millis{0}, total - (now - *r->picking_since));
}

}  // namespace fleetpick::controller
