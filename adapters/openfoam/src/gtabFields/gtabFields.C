#include "gtabFields.H"
#include "addToRunTimeSelectionTable.H"
#include "calculatedFvPatchFields.H"
#include "gtabMaterial.H"

#include <vector>

namespace Foam
{
namespace functionObjects
{
    defineTypeNameAndDebug(gtabFields, 0);
    addToRunTimeSelectionTable(functionObject, gtabFields, dictionary);
}
}

static const char* const resultNames[] = {"t_br", "breakupRate", "regime", "Ad_eta"};

Foam::functionObjects::gtabFields::gtabFields
(
    const word& name,
    const Time& runTime,
    const dictionary& dict
)
:
    fvMeshFunctionObject(name, runTime, dict),
    kName_("k"),
    epsilonName_("epsilon"),
    noBreakupTime_(1e30),
    base_(),
    coefficients_()
{
    read(dict);
    addField("t_br", dimTime);
    addField("breakupRate", dimless/dimTime);
    addField("regime", dimless);
    addField("Ad_eta", dimless);
}

void Foam::functionObjects::gtabFields::addField
(
    const word& name,
    const dimensionSet& dims
)
{
    if (!mesh_.foundObject<volScalarField>(name))
    {
        volScalarField* f = new volScalarField
        (
            IOobject(name, time_.timeName(), mesh_, IOobject::NO_READ, IOobject::NO_WRITE),
            mesh_,
            dimensionedScalar(dims, Zero),
            calculatedFvPatchScalarField::typeName
        );
        mesh_.objectRegistry::store(f);
    }
}

bool Foam::functionObjects::gtabFields::read(const dictionary& dict)
{
    fvMeshFunctionObject::read(dict);
    kName_ = dict.lookupOrDefault<word>("k", "k");
    epsilonName_ = dict.lookupOrDefault<word>("epsilon", "epsilon");
    noBreakupTime_ = dict.lookupOrDefault<scalar>("noBreakupTime", 1e30);
    base_ = gtabAdapter::readCase(dict);
    coefficients_ = gtabAdapter::readCoefficients(dict);
    gtabAdapter::validate(base_, coefficients_, dict);
    gtabAdapter::readThreads(dict);
    return true;
}

bool Foam::functionObjects::gtabFields::execute()
{
    const volScalarField& k = lookupObject<volScalarField>(kName_);
    const volScalarField& epsilon = lookupObject<volScalarField>(epsilonName_);

    // Every cell, then every boundary face, in one batch.
    std::vector<GtabCase> cases;
    cases.reserve(mesh_.nCells() + mesh_.nBoundaryFaces());
    auto add = [&](scalar kv, scalar ev)
    {
        GtabCase c = base_;
        c.turbulence_a = kv;
        c.turbulence_b = ev;
        cases.push_back(c);
    };
    forAll(k, celli)
    {
        add(k[celli], epsilon[celli]);
    }
    forAll(k.boundaryField(), patchi)
    {
        const fvPatchScalarField& kp = k.boundaryField()[patchi];
        const fvPatchScalarField& ep = epsilon.boundaryField()[patchi];
        forAll(kp, facei)
        {
            add(kp[facei], ep[facei]);
        }
    }

    std::vector<GtabPrediction> out(cases.size());
    std::vector<int32_t> status(cases.size());
    // A cell outside the model's range (status != GTAB_OK) is marked, not fatal.
    gtab_predict_batch(cases.data(), cases.size(), &coefficients_, out.data(), status.data());

    volScalarField* fields[4];
    for (int i = 0; i < 4; ++i)
    {
        fields[i] = &lookupObjectRef<volScalarField>(resultNames[i]);
    }
    label outside = 0;
    auto assign = [&](std::size_t i, scalar& tBr, scalar& rate, scalar& regime, scalar& adEta)
    {
        const GtabPrediction& p = out[i];
        if (status[i] != GTAB_OK)
        {
            ++outside;
            tBr = noBreakupTime_;
            rate = 0;
            regime = -1;
            adEta = 0;
            return;
        }
        tBr = p.regime == GTAB_REGIME_NONE ? noBreakupTime_ : p.t_br;
        rate = p.breakup_rate;
        regime = p.regime;
        adEta = p.ad_eta;
    };
    std::size_t i = 0;
    forAll(k, celli)
    {
        assign
        (
            i++,
            fields[0]->primitiveFieldRef()[celli],
            fields[1]->primitiveFieldRef()[celli],
            fields[2]->primitiveFieldRef()[celli],
            fields[3]->primitiveFieldRef()[celli]
        );
    }
    forAll(k.boundaryField(), patchi)
    {
        forAll(k.boundaryField()[patchi], facei)
        {
            assign
            (
                i++,
                fields[0]->boundaryFieldRef()[patchi][facei],
                fields[1]->boundaryFieldRef()[patchi][facei],
                fields[2]->boundaryFieldRef()[patchi][facei],
                fields[3]->boundaryFieldRef()[patchi][facei]
            );
        }
    }
    reduce(outside, sumOp<label>());
    if (outside)
    {
        Info<< type() << " " << name() << ": " << outside
            << " cells or faces outside the model's range (regime -1)" << endl;
    }
    return true;
}

bool Foam::functionObjects::gtabFields::write()
{
    for (const char* n : resultNames)
    {
        const volScalarField& f = lookupObject<volScalarField>(n);
        Log << "    writing " << f.name() << endl;
        f.write();
    }
    return true;
}
