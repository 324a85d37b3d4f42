<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="pid_controller"
  guid="{4f1c2b7e-8a35-4d6c-9e02-6b7d1a3c5e90}"
  description="Discrete PID on the lateral position y (controllers/pid.py as a Co-Simulation FMU): each doStep(t, dt) is one sample with the inputs at t; delta = min(max(kc e + ki (I + e dt) - kd (y - y_prev)/dt, -delta_max), delta_max), e = y_ref - y, derivative on the measurement (0 at the first sample), conditional integration. The output after the step is the wheel angle to hold over [t, t + dt)."
  generationTool="testbench example"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="pid_controller"
    canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="false"
    canGetAndSetFMUstate="false"
    canSerializeFMUstate="false"
    providesDirectionalDerivative="false">
    <SourceFiles>
      <File name="model.c"/>
      <File name="model_api.c"/>
      <File name="fmi2_api.c"/>
    </SourceFiles>
  </CoSimulation>

  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logStatusError" description="Errors (always reported)"/>
    <Category name="logCalls" description="Every FMI call (only with debug logging on)"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="12" stepSize="0.1"/>

  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="time" valueReference="0" causality="independent" variability="continuous" description="Simulation time">
      <Real unit="s"/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="delta" valueReference="1" causality="output" variability="discrete" initial="exact" description="Wheel angle of the last sample, to hold until the next">
      <Real unit="rad" start="0"/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="y" valueReference="2" causality="input" variability="discrete" description="Measured lateral position">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="y_ref" valueReference="3" causality="input" variability="discrete" description="Reference lateral position">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="kc" valueReference="4" causality="parameter" variability="fixed" initial="exact" description="Proportional gain (rad per m)">
      <Real start="0.13"/>
    </ScalarVariable>
    <!-- index 6 -->
    <ScalarVariable name="ki" valueReference="5" causality="parameter" variability="fixed" initial="exact" description="Integral gain (rad per m s)">
      <Real start="0.001"/>
    </ScalarVariable>
    <!-- index 7 -->
    <ScalarVariable name="kd" valueReference="6" causality="parameter" variability="fixed" initial="exact" description="Derivative gain on the measurement (rad s per m)">
      <Real start="0.035"/>
    </ScalarVariable>
    <!-- index 8 -->
    <ScalarVariable name="delta_max" valueReference="7" causality="parameter" variability="fixed" initial="exact" description="Output saturation |delta| &lt;= delta_max (pi/8)">
      <Real unit="rad" start="0.39269908169872414"/>
    </ScalarVariable>
    <!-- index 9 -->
    <ScalarVariable name="error" valueReference="8" causality="local" variability="discrete" initial="exact" description="y_ref - y of the last sample">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <!-- index 10 -->
    <ScalarVariable name="integral" valueReference="9" causality="local" variability="discrete" initial="exact" description="Integral of the error after the last sample">
      <Real start="0"/>
    </ScalarVariable>
    <!-- index 11 -->
    <ScalarVariable name="unsaturated" valueReference="10" causality="local" variability="discrete" initial="exact" description="The PID output of the last sample before saturation">
      <Real unit="rad" start="0"/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies=""/>
    </Outputs>
  </ModelStructure>

</fmiModelDescription>
