<?xml version="1.0" encoding="UTF-8"?>
<!-- The paper's CSTR (eq 37 / RK4) as an FMI 3.0 co-simulation FMU. Built by hil-fmu-cstr: the
     instantiationToken must equal hil_fmu_cstr::INSTANTIATION_TOKEN_FMI3
     (fmi3InstantiateCoSimulation checks it). -->
<fmiModelDescription
  fmiVersion="3.0"
  modelName="hil_cstr"
  instantiationToken="{3235e12b-3b21-4a52-8ba3-90daf45fd4d7}"
  description="CSTR of 'Unrestricted Horizon Predictive Control applied to a nonlinear SISO system', section 5: discrete eq (37) or RK4 of its continuous model, dimensionless (Hernandez and Arkun 1993)"
  generationTool="hil-fmu-cstr"
  version="0.1.0"
  variableNamingConvention="flat">

  <CoSimulation
    modelIdentifier="hil_cstr"
    canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUState="false"
    canSerializeFMUState="false"
    providesDirectionalDerivatives="false"
    providesAdjointDerivatives="false"
    maxOutputDerivativeOrder="0"
    providesIntermediateUpdate="false"
    mightReturnEarlyFromDoStep="false"
    canReturnEarlyAfterIntermediateUpdate="false"
    hasEventMode="false"/>

  <UnitDefinitions>
    <Unit name="1"/>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logStatusError" description="Calls that return fmi3Error, with the reason (a non-finite state, a refused value, a call out of sequence, an unsupported function)"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="60" stepSize="0.3"/>

  <ModelVariables>
    <Float64 name="u" valueReference="0" causality="input" variability="continuous" start="0" unit="1" description="Cooling jacket temperature, held over each communication step (u(k-1) of eq 37)"/>
    <Float64 name="y" valueReference="1" causality="output" variability="continuous" initial="calculated" unit="1" description="Reactor temperature y = x2"/>
    <Float64 name="x1" valueReference="2" causality="output" variability="continuous" initial="calculated" unit="1" description="Reactant concentration x1"/>
    <Float64 name="da" valueReference="3" causality="parameter" variability="tunable" initial="exact" start="0.072" unit="1" description="Damkoehler number Da"/>
    <Float64 name="phi" valueReference="4" causality="parameter" variability="tunable" initial="exact" start="20.0" unit="1" description="Activation energy phi"/>
    <Float64 name="b" valueReference="5" causality="parameter" variability="tunable" initial="exact" start="8.0" unit="1" description="Heat of reaction coefficient B"/>
    <Float64 name="beta" valueReference="6" causality="parameter" variability="tunable" initial="exact" start="0.3" unit="1" description="Heat transfer coefficient beta"/>
    <Float64 name="x1_0" valueReference="7" causality="parameter" variability="fixed" initial="exact" start="0.0" unit="1" description="Initial concentration x1(0)"/>
    <Float64 name="x2_0" valueReference="8" causality="parameter" variability="fixed" initial="exact" start="0.0" unit="1" description="Initial temperature x2(0)"/>
    <Int32 name="substeps" valueReference="9" causality="parameter" variability="fixed" initial="exact" start="0" min="0" description="0: one step of the discrete eq (37) per communication step; N &gt;= 1: classic RK4 of the continuous model with N sub-steps"/>
    <Float64 name="time" valueReference="10" causality="independent" variability="continuous" unit="s" description="Simulation time (seconds in the stack, sampling period 0.3 s)"/>
  </ModelVariables>

  <ModelStructure>
    <!-- No direct feed-through: y(k) and x1(k) depend on u(k-1) through the state only. -->
    <Output valueReference="1" dependencies=""/>
    <Output valueReference="2" dependencies=""/>
    <InitialUnknown valueReference="1" dependencies="8"/>
    <InitialUnknown valueReference="2" dependencies="7"/>
  </ModelStructure>

</fmiModelDescription>
