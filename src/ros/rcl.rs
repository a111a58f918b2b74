//! The `rcl_interfaces` parameter types the node's parameters, its recordings and
//! replay share: ros2-client's with the `ros` feature (the node serves and
//! publishes them over DDS), and otherwise the same definitions without DDS
//! ([`wire`]: what a replay-only build, such as the Python package, uses). Both
//! serialise to the same CDR bytes (tested), so recordings read the same either way.

#[cfg(feature = "ros")]
pub use ros2_client::{parameters::raw, ParameterValue};

#[cfg(not(feature = "ros"))]
pub use wire::{raw, ParameterType, ParameterValue};

#[cfg(feature = "ros")]
pub use ros2_client::parameters::ParameterType;

/// The `stamp` of a [`raw::ParameterEvent`] at `ns` nanoseconds since the epoch.
#[cfg(feature = "ros")]
pub fn event_stamp(ns: u64) -> ros2_client::builtin_interfaces::Time {
    ros2_client::ROSTime::from_nanos(i64::try_from(ns).unwrap_or(i64::MAX)).into()
}

/// The `stamp` of a [`raw::ParameterEvent`] at `ns` nanoseconds since the epoch.
#[cfg(not(feature = "ros"))]
pub fn event_stamp(ns: u64) -> crate::ros::msgs::Time {
    crate::ros::msgs::ns_time(ns)
}

/// `rcl_interfaces` parameter values and messages, as ros2-client 0.12 defines them.
#[cfg_attr(feature = "ros", allow(dead_code))]
pub mod wire {
    /// A parameter's value (`rcl_interfaces/msg/ParameterValue`, by type).
    #[derive(Debug, Clone, PartialEq)]
    #[allow(missing_docs)]
    pub enum ParameterValue {
        NotSet,
        Boolean(bool),
        Integer(i64),
        Double(f64),
        String(String),
        ByteArray(Vec<u8>),
        BooleanArray(Vec<bool>),
        IntegerArray(Vec<i64>),
        DoubleArray(Vec<f64>),
        StringArray(Vec<String>),
    }

    /// A parameter's type (what error messages name).
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    #[allow(missing_docs)]
    pub enum ParameterType {
        NotSet = 0,
        Bool = 1,
        Integer = 2,
        Double = 3,
        String = 4,
        ByteArray = 5,
        BoolArray = 6,
        IntegerArray = 7,
        DoubleArray = 8,
        StringArray = 9,
    }

    impl ParameterValue {
        /// Its type.
        pub fn to_parameter_type(&self) -> ParameterType {
            match self {
                ParameterValue::NotSet => ParameterType::NotSet,
                ParameterValue::Boolean(_) => ParameterType::Bool,
                ParameterValue::Integer(_) => ParameterType::Integer,
                ParameterValue::Double(_) => ParameterType::Double,
                ParameterValue::String(_) => ParameterType::String,
                ParameterValue::ByteArray(_) => ParameterType::ByteArray,
                ParameterValue::BooleanArray(_) => ParameterType::BoolArray,
                ParameterValue::IntegerArray(_) => ParameterType::IntegerArray,
                ParameterValue::DoubleArray(_) => ParameterType::DoubleArray,
                ParameterValue::StringArray(_) => ParameterType::StringArray,
            }
        }
    }

    /// The messages as on the wire.
    pub mod raw {
        use crate::ros::msgs::Time;
        use serde::{Deserialize, Serialize};

        /// `rcl_interfaces/msg/ParameterEvent`.
        #[derive(Debug, Clone, Serialize, Deserialize)]
        #[allow(missing_docs)]
        pub struct ParameterEvent {
            pub stamp: Time,
            /// The fully qualified node name.
            pub node: String,
            pub new_parameters: Vec<Parameter>,
            pub changed_parameters: Vec<Parameter>,
            pub deleted_parameters: Vec<Parameter>,
        }

        /// `rcl_interfaces/msg/Parameter`.
        #[derive(Debug, Clone, Serialize, Deserialize)]
        #[allow(missing_docs)]
        pub struct Parameter {
            pub name: String,
            pub value: ParameterValue,
        }

        /// `rcl_interfaces/msg/ParameterValue`.
        #[derive(Debug, Clone, Serialize, Deserialize)]
        #[allow(missing_docs)]
        pub struct ParameterValue {
            pub ptype: u8,
            pub boolean_value: bool,
            pub int_value: i64,
            pub double_value: f64,
            pub string_value: String,
            pub byte_array: Vec<u8>,
            pub bool_array: Vec<bool>,
            pub int_array: Vec<i64>,
            pub double_array: Vec<f64>,
            pub string_array: Vec<String>,
        }

        /// `rcl_interfaces/msg/ParameterType`'s constants.
        pub struct ParameterType {}

        #[allow(missing_docs)]
        impl ParameterType {
            pub const NOT_SET: u8 = 0;
            pub const BOOL: u8 = 1;
            pub const INTEGER: u8 = 2;
            pub const DOUBLE: u8 = 3;
            pub const STRING: u8 = 4;
            pub const BYTE_ARRAY: u8 = 5;
            pub const BOOL_ARRAY: u8 = 6;
            pub const INTEGER_ARRAY: u8 = 7;
            pub const DOUBLE_ARRAY: u8 = 8;
            pub const STRING_ARRAY: u8 = 9;
        }
    }

    impl From<raw::ParameterValue> for ParameterValue {
        fn from(r: raw::ParameterValue) -> Self {
            use raw::ParameterType as T;
            match r.ptype {
                T::BOOL => ParameterValue::Boolean(r.boolean_value),
                T::INTEGER => ParameterValue::Integer(r.int_value),
                T::DOUBLE => ParameterValue::Double(r.double_value),
                T::STRING => ParameterValue::String(r.string_value),
                T::BYTE_ARRAY => ParameterValue::ByteArray(r.byte_array),
                T::BOOL_ARRAY => ParameterValue::BooleanArray(r.bool_array),
                T::INTEGER_ARRAY => ParameterValue::IntegerArray(r.int_array),
                T::DOUBLE_ARRAY => ParameterValue::DoubleArray(r.double_array),
                T::STRING_ARRAY => ParameterValue::StringArray(r.string_array),
                _ => ParameterValue::NotSet,
            }
        }
    }

    impl From<ParameterValue> for raw::ParameterValue {
        fn from(p: ParameterValue) -> Self {
            use raw::ParameterType as T;
            let mut v = raw::ParameterValue {
                ptype: T::NOT_SET,
                boolean_value: false,
                int_value: 0,
                double_value: 0.0,
                string_value: String::new(),
                byte_array: Vec::new(),
                bool_array: Vec::new(),
                int_array: Vec::new(),
                double_array: Vec::new(),
                string_array: Vec::new(),
            };
            match p {
                ParameterValue::NotSet => {}
                ParameterValue::Boolean(b) => (v.ptype, v.boolean_value) = (T::BOOL, b),
                ParameterValue::Integer(i) => (v.ptype, v.int_value) = (T::INTEGER, i),
                ParameterValue::Double(d) => (v.ptype, v.double_value) = (T::DOUBLE, d),
                ParameterValue::String(s) => (v.ptype, v.string_value) = (T::STRING, s),
                ParameterValue::ByteArray(a) => (v.ptype, v.byte_array) = (T::BYTE_ARRAY, a),
                ParameterValue::BooleanArray(a) => (v.ptype, v.bool_array) = (T::BOOL_ARRAY, a),
                ParameterValue::IntegerArray(a) => (v.ptype, v.int_array) = (T::INTEGER_ARRAY, a),
                ParameterValue::DoubleArray(a) => (v.ptype, v.double_array) = (T::DOUBLE_ARRAY, a),
                ParameterValue::StringArray(a) => (v.ptype, v.string_array) = (T::STRING_ARRAY, a),
            }
            v
        }
    }
}

#[cfg(all(test, feature = "ros"))]
mod tests {
    use super::wire;
    use ros2_client::parameters::raw as theirs;

    fn values() -> Vec<(wire::ParameterValue, ros2_client::ParameterValue)> {
        use ros2_client::ParameterValue as T;
        use wire::ParameterValue as O;
        vec![
            (O::NotSet, T::NotSet),
            (O::Boolean(true), T::Boolean(true)),
            (O::Integer(-7), T::Integer(-7)),
            (O::Double(0.25), T::Double(0.25)),
            (O::String("hand".into()), T::String("hand".into())),
            (O::ByteArray(vec![1, 2]), T::ByteArray(vec![1, 2])),
            (
                O::BooleanArray(vec![true, false]),
                T::BooleanArray(vec![true, false]),
            ),
            (O::IntegerArray(vec![3, -4]), T::IntegerArray(vec![3, -4])),
            (
                O::DoubleArray(vec![1.5, -2.5]),
                T::DoubleArray(vec![1.5, -2.5]),
            ),
            (
                O::StringArray(vec!["a".into()]),
                T::StringArray(vec!["a".into()]),
            ),
        ]
    }

    /// A parameter event of either definition is the same CDR bytes, and each
    /// decodes the other's to the same values.
    #[test]
    fn the_wire_types_serialise_as_ros2_clients() {
        let (ours, theirs_v): (Vec<_>, Vec<_>) = values().into_iter().unzip();
        let event = wire::raw::ParameterEvent {
            stamp: crate::ros::msgs::Time {
                sec: 12,
                nanosec: 345,
            },
            node: "/graspkit".into(),
            new_parameters: Vec::new(),
            changed_parameters: ours
                .iter()
                .enumerate()
                .map(|(i, v)| wire::raw::Parameter {
                    name: format!("p{i}"),
                    value: v.clone().into(),
                })
                .collect(),
            deleted_parameters: vec![wire::raw::Parameter {
                name: "gone".into(),
                value: wire::ParameterValue::NotSet.into(),
            }],
        };
        let reference = theirs::ParameterEvent {
            stamp: ros2_client::ROSTime::from_nanos(12_000_000_345).into(),
            node: "/graspkit".into(),
            new_parameters: Vec::new(),
            changed_parameters: theirs_v
                .iter()
                .enumerate()
                .map(|(i, v)| theirs::Parameter {
                    name: format!("p{i}"),
                    value: v.clone().into(),
                })
                .collect(),
            deleted_parameters: vec![theirs::Parameter {
                name: "gone".into(),
                value: ros2_client::ParameterValue::NotSet.into(),
            }],
        };
        type Le = byteorder::LittleEndian;
        let a = cdr_encoding::to_vec::<_, Le>(&event).unwrap();
        let b = cdr_encoding::to_vec::<_, Le>(&reference).unwrap();
        assert_eq!(a, b);
        let (back, _) = cdr_encoding::from_bytes::<wire::raw::ParameterEvent, Le>(&b).unwrap();
        for (p, v) in back.changed_parameters.into_iter().zip(&ours) {
            assert_eq!(&wire::ParameterValue::from(p.value), v, "{}", p.name);
        }
        assert_eq!((back.stamp.sec, back.stamp.nanosec), (12, 345));
        for (o, t) in values() {
            assert_eq!(
                format!("{:?}", o.to_parameter_type()),
                format!("{:?}", t.to_parameter_type())
            );
            assert_eq!(o.to_parameter_type() as u8, t.to_parameter_type() as u8);
        }
    }
}
