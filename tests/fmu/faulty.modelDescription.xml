<?xml version="1.0" encoding="UTF-8"?>
<!-- The model description of faulty.c (tests/fmu/faulty.c documents the modes). A
     template: @MODE_START@ is replaced by the compiled-in start value of mode
     (-DFAULTY_MODE_START, 0 by default; tests/src/fmu_fixtures.rs). The guid must equal
     FAULTY_GUID of faulty.c. -->
<fmiModelDescription
  fmiVersion="2.0"
  modelName="faulty"
  guid="{4c1d2a6e-9b0f-4e53-8a77-faa17f0c0de5}"
  description="First-order lag y' = -y + u that fails on request (mode)"
  generationTool="hand-written (hil tests/fmu)"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">
  <CoSimulation
    modelIdentifier="faulty"
    canHandleVariableCommunicationStepSize="true"
    canNotUseMemoryManagementFunctions="true"/>
  <UnitDefinitions>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusDiscard" description="fmi2Discard messages"/>
    <Category name="logStatusError" description="fmi2Error messages"/>
    <Category name="logStatusFatal" description="fmi2Fatal messages"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="3" stepSize="0.3"/>
  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="u" valueReference="0" causality="input" variability="continuous"
      description="input of the lag">
      <Real start="0"/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous"
      initial="exact" description="state and output of the lag">
      <Real start="0"/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="mode" valueReference="100" causality="parameter"
      variability="fixed" description="0 normal, 1 error, 2 discard, 3 fatal, 4 SIGSEGV, 5 hang, 6 no instance, 7 slow step">
      <Integer start="@MODE_START@" min="0" max="7"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="fault_time" valueReference="101" causality="parameter"
      variability="fixed" description="the fault strikes in the first step starting at or after it">
      <Real unit="s" start="1"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="slow_factor" valueReference="102" causality="parameter"
      variability="fixed" description="mode 7 sleeps 2 h slow_factor s of wall clock per step">
      <Real start="1" min="0"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies=""/>
    </Outputs>
  </ModelStructure>
</fmiModelDescription>
