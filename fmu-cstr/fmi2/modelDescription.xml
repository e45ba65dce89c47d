<?xml version="1.0" encoding="UTF-8"?>
<!-- The paper's CSTR (eq 37 / RK4) as an FMI 2.0 co-simulation FMU. Built by hil-fmu-cstr: the
     guid must equal hil_fmu_cstr::GUID_FMI2 (fmi2Instantiate checks it). Variable index = value
     reference + 1 (the ModelStructure's dependencies are indices). -->
<fmiModelDescription
  fmiVersion="2.0"
  modelName="hil_cstr"
  guid="{a1dcbd65-b2ee-46b6-b8d4-c1a1aa639341}"
  description="CSTR of 'Unrestricted Horizon Predictive Control applied to a nonlinear SISO system', section 5: discrete eq (37) or RK4 of its continuous model, dimensionless (Hernandez and Arkun 1993)"
  generationTool="hil-fmu-cstr"
  version="0.1.0"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="hil_cstr"
    canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="false"
    canSerializeFMUstate="false"
    providesDirectionalDerivative="false"/>

  <UnitDefinitions>
    <Unit name="1"/>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logStatusError" description="Calls that return fmi2Error, with the reason (a non-finite state, a refused value, a call out of sequence)"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="60" stepSize="0.3"/>

  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="u" valueReference="0" causality="input" variability="continuous" description="Cooling jacket temperature, held over each communication step (u(k-1) of eq 37)">
      <Real unit="1" start="0"/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous" initial="calculated" description="Reactor temperature y = x2">
      <Real unit="1"/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="x1" valueReference="2" causality="output" variability="continuous" initial="calculated" description="Reactant concentration x1">
      <Real unit="1"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="da" valueReference="3" causality="parameter" variability="tunable" initial="exact" description="Damkoehler number Da">
      <Real unit="1" start="0.072"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="phi" valueReference="4" causality="parameter" variability="tunable" initial="exact" description="Activation energy phi">
      <Real unit="1" start="20.0"/>
    </ScalarVariable>
    <!-- index 6 -->
    <ScalarVariable name="b" valueReference="5" causality="parameter" variability="tunable" initial="exact" description="Heat of reaction coefficient B">
      <Real unit="1" start="8.0"/>
    </ScalarVariable>
    <!-- index 7 -->
    <ScalarVariable name="beta" valueReference="6" causality="parameter" variability="tunable" initial="exact" description="Heat transfer coefficient beta">
      <Real unit="1" start="0.3"/>
    </ScalarVariable>
    <!-- index 8 -->
    <ScalarVariable name="x1_0" valueReference="7" causality="parameter" variability="fixed" initial="exact" description="Initial concentration x1(0)">
      <Real unit="1" start="0.0"/>
    </ScalarVariable>
    <!-- index 9 -->
    <ScalarVariable name="x2_0" valueReference="8" causality="parameter" variability="fixed" initial="exact" description="Initial temperature x2(0)">
      <Real unit="1" start="0.0"/>
    </ScalarVariable>
    <!-- index 10 -->
    <ScalarVariable name="substeps" valueReference="9" causality="parameter" variability="fixed" initial="exact" description="0: one step of the discrete eq (37) per communication step; N &gt;= 1: classic RK4 of the continuous model with N sub-steps">
      <Integer start="0" min="0"/>
    </ScalarVariable>
    <!-- index 11 -->
    <ScalarVariable name="time" valueReference="10" causality="independent" variability="continuous" description="Simulation time (seconds in the stack, sampling period 0.3 s)">
      <Real unit="s"/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <!-- No direct feed-through: y(k) and x1(k) depend on u(k-1) through the state only. -->
      <Unknown index="2" dependencies=""/>
      <Unknown index="3" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2" dependencies="9"/>
      <Unknown index="3" dependencies="8"/>
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
