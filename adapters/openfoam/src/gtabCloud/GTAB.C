#include "GTAB.H"
#include "gtabMaterial.H"

#include <cmath>

template<class CloudType>
Foam::GTAB<CloudType>::GTAB(const dictionary& dict, CloudType& owner)
:
    BreakupModel<CloudType>(dict, owner, typeName, false),
    base_(),
    coefficients_()
{
    dictionary material(this->coeffDict());
    if (!material.found("aggregate_diameter"))
    {
        material.add("aggregate_diameter", 20*material.get<scalar>("particle_diameter"));
    }
    base_ = gtabAdapter::readCase(material);
    // The coefficients sit in GTABCoeffs beside the material.
    dictionary wrapped;
    wrapped.add("GTABCoeffs", this->coeffDict());
    coefficients_ = gtabAdapter::readCoefficients(wrapped);
    gtabAdapter::validate(base_, coefficients_, this->coeffDict());
}

template<class CloudType>
Foam::GTAB<CloudType>::GTAB(const GTAB<CloudType>& bum)
:
    BreakupModel<CloudType>(bum),
    base_(bum.base_),
    coefficients_(bum.coefficients_)
{}

template<class CloudType>
bool Foam::GTAB<CloudType>::update
(
    const scalar dt,
    const vector&,
    scalar& d,
    scalar& tc,
    scalar& ms,
    scalar& nParticle,
    scalar& KHindex,
    scalar& y,
    scalar& yDot,
    const scalar d0,
    const scalar,
    const scalar,
    const scalar,
    const vector&,
    const scalar,
    const scalar,
    const vector&,
    const scalar,
    const scalar,
    scalar&,
    scalar&
)
{
    // ms and KHindex carry k and epsilon (GTABCarrier); unknown before the first.
    if (dt <= 0 || !(ms > 0) || !(KHindex > 0))
    {
        return false;
    }
    GtabCase c = base_;
    c.aggregate_diameter = d0;
    c.turbulence_kind = GTAB_TURBULENCE_K_EPSILON;
    c.turbulence_a = ms;
    c.turbulence_b = KHindex;

    GtabParcel g;
    if (gtab_parcel_init(&c, &g) != GTAB_OK)
    {
        return false;  // outside the model's range: the parcel waits
    }
    const scalar n0 = g.n_c;
    // tc >= 0: the G-TAB age before breakup; tc < 0: broken at age -1 - tc.
    const bool broken = tc < 0;
    g.y = y;
    g.dydt = yDot;
    g.age = broken ? -1 - tc : tc;
    g.n_c = min(n0, n0*pow3(d/d0));
    g.broken = broken ? 1 : 0;
    g.breakup_age = broken ? -1 - tc : std::nan("");
    const scalar nBefore = g.n_c;
    GtabParcelStep step;
    if (gtab_parcel_advance(&g, &c, &coefficients_, dt, &step) != GTAB_OK)
    {
        return false;
    }
    y = g.y;
    yDot = g.dydt;
    tc = g.broken ? -1 - g.breakup_age : g.age;
    if (g.n_c < nBefore)
    {
        const scalar dNew = g.n_c <= 1 ? base_.particle_diameter : d0*std::cbrt(g.n_c/n0);
        if (dNew < d)
        {
            nParticle *= pow3(d/dNew);
            d = dNew;
        }
    }
    return false;
}
