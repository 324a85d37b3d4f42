<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="3.0"
  modelName="pid_controller"
  instantiationToken="{4f1c2b7e-8a35-4d6c-9e02-6b7d1a3c5e90}"
  description="Discrete PID on the lateral position y (controllers/pid.py as a Co-Simulation FMU): each doStep(t, dt) is one sample with the inputs at t; delta = min(max(kc e + ki (I + e dt) - kd (y - y_prev)/dt, -delta_max), delta_max), e = y_ref - y, derivative on the measurement (0 at the first sample), conditional integration. The output after the step is the wheel angle to hold over [t, t + dt)."
  generationTool="testbench example"
  variableNamingConvention="flat">

  <CoSimulation
    modelIdentifier="pid_controller"
    canHandleVariableCommunicationStepSize="true"
    canBeInstantiatedOnlyOncePerProcess="false"
    canGetAndSetFMUState="false"
    canSerializeFMUState="false"
    providesDirectionalDerivatives="false"
    providesAdjointDerivatives="false"
    hasEventMode="false"
    providesIntermediateUpdate="false"
    mightReturnEarlyFromDoStep="false"
    canReturnEarlyAfterIntermediateUpdate="false"
    maxOutputDerivativeOrder="0"/>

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
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" unit="s" description="Simulation time"/>
    <Float64 name="delta" valueReference="1" causality="output" variability="discrete" initial="exact" start="0" unit="rad" description="Wheel angle of the last sample, to hold until the next"/>
    <Float64 name="y" valueReference="2" causality="input" variability="discrete" start="0" unit="m" description="Measured lateral position"/>
    <Float64 name="y_ref" valueReference="3" causality="input" variability="discrete" start="0" unit="m" description="Reference lateral position"/>
    <Float64 name="kc" valueReference="4" causality="parameter" variability="fixed" start="0.13" description="Proportional gain (rad per m)"/>
    <Float64 name="ki" valueReference="5" causality="parameter" variability="fixed" start="0.001" description="Integral gain (rad per m s)"/>
    <Float64 name="kd" valueReference="6" causality="parameter" variability="fixed" start="0.035" description="Derivative gain on the measurement (rad s per m)"/>
    <Float64 name="delta_max" valueReference="7" causality="parameter" variability="fixed" start="0.39269908169872414" unit="rad" description="Output saturation |delta| &lt;= delta_max (pi/8)"/>
    <Float64 name="error" valueReference="8" causality="local" variability="discrete" initial="exact" start="0" unit="m" description="y_ref - y of the last sample"/>
    <Float64 name="integral" valueReference="9" causality="local" variability="discrete" initial="exact" start="0" description="Integral of the error after the last sample"/>
    <Float64 name="unsaturated" valueReference="10" causality="local" variability="discrete" initial="exact" start="0" unit="rad" description="The PID output of the last sample before saturation"/>
  </ModelVariables>

  <ModelStructure>
    <Output valueReference="1" dependencies=""/>
  </ModelStructure>

</fmiModelDescription>
