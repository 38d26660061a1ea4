<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="CBicycle"
  guid="{6f3b2c1e-8d4a-4f5b-9c7e-1a2b3c4d5e6f}"
  description="Hand-written C 2-DOF linear bicycle vehicle with global pose (test double for VehicleBicycle)"
  author="nms-cosim tests"
  version="1.0"
  generationTool="hand-written C (tests/c_vehicle)"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="CBicycle"
    needsExecutionTool="false"
    canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="false"
    canGetAndSetFMUstate="false"
    canSerializeFMUstate="false"
    providesDirectionalDerivative="false"/>

  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="deg"><BaseUnit rad="1" factor="0.017453292519943295"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="kg.m2"><BaseUnit kg="1" m="2"/></Unit>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="N/rad"><BaseUnit kg="1" m="1" s="-2" rad="-1"/></Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logStatusWarning" description="warnings"/>
    <Category name="logStatusError" description="errors"/>
    <Category name="logAll" description="debug messages"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.001"/>

  <ModelVariables>
    <!-- index 1..7: parameters -->
    <ScalarVariable name="speed" valueReference="0" causality="parameter" variability="fixed" initial="exact"
                    description="constant longitudinal speed vx">
      <Real unit="m/s" start="22.2222222"/>
    </ScalarVariable>
    <ScalarVariable name="mass" valueReference="1" causality="parameter" variability="fixed" initial="exact"
                    description="vehicle mass m">
      <Real unit="kg" start="1700"/>
    </ScalarVariable>
    <ScalarVariable name="inertia" valueReference="2" causality="parameter" variability="fixed" initial="exact"
                    description="yaw moment of inertia Iz">
      <Real unit="kg.m2" start="2500"/>
    </ScalarVariable>
    <ScalarVariable name="lf" valueReference="3" causality="parameter" variability="fixed" initial="exact"
                    description="CG to front axle distance a">
      <Real unit="m" start="1.44"/>
    </ScalarVariable>
    <ScalarVariable name="lr" valueReference="4" causality="parameter" variability="fixed" initial="exact"
                    description="CG to rear axle distance b">
      <Real unit="m" start="1.448"/>
    </ScalarVariable>
    <ScalarVariable name="cf" valueReference="5" causality="parameter" variability="fixed" initial="exact"
                    description="front axle cornering stiffness Cf">
      <Real unit="N/rad" start="60000"/>
    </ScalarVariable>
    <ScalarVariable name="cr" valueReference="6" causality="parameter" variability="fixed" initial="exact"
                    description="rear axle cornering stiffness Cr">
      <Real unit="N/rad" start="60000"/>
    </ScalarVariable>

    <!-- index 8..9: inputs -->
    <ScalarVariable name="steer_deg" valueReference="10" causality="input" variability="continuous"
                    description="front road-wheel angle in degrees">
      <Real unit="deg" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="side_force" valueReference="11" causality="input" variability="continuous"
                    description="lateral force on the body at the front axle">
      <Real unit="N" start="0"/>
    </ScalarVariable>

    <!-- index 10..17: outputs -->
    <ScalarVariable name="front_force" valueReference="20" causality="output" variability="continuous" initial="calculated"
                    description="front axle lateral tyre force Fyf">
      <Real unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="front_slip" valueReference="21" causality="output" variability="continuous" initial="calculated"
                    description="front axle slip angle alpha_f">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="pos_x" valueReference="22" causality="output" variability="continuous" initial="calculated"
                    description="CG global X">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="pos_y" valueReference="23" causality="output" variability="continuous" initial="calculated"
                    description="CG global Y">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="heading" valueReference="24" causality="output" variability="continuous" initial="calculated"
                    description="yaw angle psi">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="yaw_vel" valueReference="25" causality="output" variability="continuous" initial="calculated"
                    description="yaw rate r">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="lat_vel" valueReference="26" causality="output" variability="continuous" initial="calculated"
                    description="lateral velocity vy, body frame">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="lat_acc" valueReference="27" causality="output" variability="continuous" initial="calculated"
                    description="lateral acceleration ay = (Fyf + Fdist + Fyr)/m">
      <Real unit="m/s2"/>
    </ScalarVariable>

    <!-- index 18..19: fault injection parameters (last, so that the indices above stay valid) -->
    <ScalarVariable name="fault_time" valueReference="7" causality="parameter" variability="fixed" initial="exact"
                    description="time from which the fault of fault_kind is injected; the default 1e300 means never">
      <Real unit="s" start="1e300"/>
    </ScalarVariable>
    <ScalarVariable name="fault_kind" valueReference="8" causality="parameter" variability="fixed" initial="exact"
                    description="injected fault: 0 none; 1 from fault_time on every output is NaN; 2 the first fmi2DoStep that ends after fault_time logs a reason and returns fmi2Discard; 3 that fmi2DoStep returns fmi2Error without logging anything; 4 from fault_time on pos_y is +infinity (the other outputs finite)">
      <Integer start="0"/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="10" dependencies="8"/>
      <Unknown index="11" dependencies="8"/>
      <Unknown index="12" dependencies=""/>
      <Unknown index="13" dependencies=""/>
      <Unknown index="14" dependencies=""/>
      <Unknown index="15" dependencies=""/>
      <Unknown index="16" dependencies=""/>
      <Unknown index="17" dependencies="8 9"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="10" dependencies="6 8 18 19"/>
      <Unknown index="11" dependencies="8 18 19"/>
      <Unknown index="12" dependencies="18 19"/>
      <Unknown index="13" dependencies="18 19"/>
      <Unknown index="14" dependencies="18 19"/>
      <Unknown index="15" dependencies="18 19"/>
      <Unknown index="16" dependencies="18 19"/>
      <Unknown index="17" dependencies="2 6 8 9 18 19"/>
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
