/*---------------------------------------------------------------------------*\
Class
    Foam::functionObjects::gtabFields

Description
    The G-TAB breakup model of cohesive aggregates (Yao & Capecelatro, JFM 911
    A10, 2021) evaluated in every cell of a RANS run from k and epsilon, as
    volScalarFields:

        t_br         time to breakup (s); no breakup: noBreakupTime (1e30 s)
        breakupRate  |dN_c/dt| of (4.15) (1/s)
        regime       0 instantaneous, 1 delayed, 2 no breakup, -1 outside the
                     model's range (e.g. k = 0 at a wall)
        Ad_eta       the turbulent adhesion number

    Boundary values are the model evaluated on the boundary values of k and
    epsilon (calculated patches). Every cell and face goes to the library in
    one gtab_predict_batch call, on `threads` threads (default 1: the solver's
    MPI ranks already use the cores; 0 follows the library's default).

Usage
    gtabFields1
    {
        type            gtabFields;
        libs            ("libgtabFunctionObjects.so");
        k               k;          // optional field names
        epsilon         epsilon;
        threads         1;
        noBreakupTime   1e30;
        particle_diameter 20e-6; particle_density 2650; hamaker 8e-19;
        aggregate_diameter 400e-6; solid_fraction 0.6; particles 5484;
        fluid_density 1.2; kinematic_viscosity 1.5e-5;
        GTABCoeffs { c_k 2e-4; }    // optional: the library's defaults
    }

    See gtabMaterial.H for every material keyword and its default.

SourceFiles
    gtabFields.C
\*---------------------------------------------------------------------------*/

#ifndef functionObjects_gtabFields_H
#define functionObjects_gtabFields_H

#include "fvMeshFunctionObject.H"
#include "volFields.H"
#include "gtab.h"

namespace Foam
{
namespace functionObjects
{

class gtabFields
:
    public fvMeshFunctionObject
{
    //- Names of the k and epsilon fields
    word kName_;
    word epsilonName_;

    //- The value written for t_br where there is no breakup (s)
    scalar noBreakupTime_;

    //- Material, aggregate and fluid (turbulence set per cell)
    GtabCase base_;

    GtabCoefficients coefficients_;

    //- Registers a result field of the given dimensions
    void addField(const word& name, const dimensionSet& dims);

public:

    TypeName("gtabFields");

    gtabFields(const word& name, const Time& runTime, const dictionary& dict);

    virtual ~gtabFields() = default;

    virtual bool read(const dictionary& dict);

    virtual bool execute();

    virtual bool write();
};

} // End namespace functionObjects
} // End namespace Foam

#endif
